"""One engine for every human model: trials, the planners' rollouts, the envs and the
command line all run the three-compartment human through the same kernel."""

from __future__ import annotations

import json

import pytest

import taskstream as ts
from taskstream.conveyor import ConveyorConfig, ConveyorModel

THREE = ConveyorConfig(n=3, horizon=6, human={"model": "three_compartment", "work_load": 0.5})


@pytest.mark.parametrize("allocator", ["heuristic", "mcts"])
def test_trials_and_rollouts_carry_the_muscle_fractions(allocator):
    model = ConveyorModel(THREE)
    options = {"iterations": 30} if allocator == "mcts" else {}
    chooser = ts.make_allocator(allocator, model, seed=2, **options)
    record = ts.run_episode(model, chooser, "bernoulli", seed=4, trace=True)
    fatigued = [step.next_state.human.fatigued for step in record.trace]
    assert all(f is not None for f in fatigued) and max(fatigued) > 0
    again = ts.run_episode(model, ts.make_allocator(allocator, model, seed=2, **options), seed=4)
    assert again.total_reward == record.total_reward


def test_the_gym_env_runs_the_model_and_starts_from_its_states():
    gym = pytest.importorskip("gymnasium")
    import taskstream.envs  # noqa: F401 (registers the env)

    env = gym.make("taskstream/Conveyor-v0", n=3, horizon=6, human="three_compartment")
    env.reset(seed=1)
    for _ in range(3):
        env.step(env.action_space.sample())
    state = env.unwrapped.core.state
    assert state.human.fatigued > 0
    env.reset(seed=2, options={"state": state.to_dict()})
    assert env.unwrapped.core.state == state


def test_the_command_line_takes_a_human_model(capsys):
    from taskstream.cli import main

    human = json.dumps({"model": "three_compartment", "step_seconds": 8})
    assert main(["episode", "--allocator", "greedy", "--n", "3", "--human", human]) == 0
    assert "total reward" in capsys.readouterr().out
