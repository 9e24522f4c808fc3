"""Common random numbers: trial i of every allocator in a scenario meets one environment."""

from __future__ import annotations

import numpy as np
import pytest
from exp_helpers import SMALL

from taskstream.allocators import Allocator
from taskstream.conveyor import ConveyorConfig, ConveyorModel
from taskstream.episode import run_episode
from taskstream.experiments import parse, plan, trial_seed


class Scripted(Allocator):
    """Plays a fixed joint-action sequence; with `noise`, draws that many numbers from its
    own stream first each step, which must not move the environment's draws."""

    def __init__(self, model, seed=None, *, script=(), noise=0):
        self.script, self.noise, self.t = list(script), noise, 0
        super().__init__(model, seed)

    def reset(self, seed=None):
        super().reset(seed)
        self.t = 0

    def act(self, state):
        self.rng.random(self.noise)
        joint = self.script[self.t % len(self.script)]
        self.t += 1
        return joint


def test_trial_seeds_are_stable_and_distinct():
    assert trial_seed(1, "n5", 0) == trial_seed(1, "n5", 0)
    seeds = {trial_seed(b, s, i) for b in (0, 1) for s in ("n5", "n9") for i in range(20)}
    assert len(seeds) == 2 * 2 * 20
    assert all(0 <= s < 2**63 for s in seeds)
    with pytest.raises(ValueError, match="seed"):
        trial_seed(-1, "n5", 0)


def test_every_allocator_of_a_scenario_gets_trial_is_seed():
    spec = parse(SMALL)
    tasks = plan(spec)
    for scenario in spec.scenarios:
        for i in range(spec.trials):
            mine = [t for t in tasks if t.scenario == scenario.name and t.trial == i]
            assert len(mine) == len(scenario.allocators)
            assert {t.seed for t in mine} == {trial_seed(spec.seed, scenario.name, i)}
    assert len({t.seed for t in tasks}) == len(spec.scenarios) * spec.trials


def _trace(model, allocator, seed):
    record = run_episode(model, allocator, "bernoulli", seed=seed, trace=True)
    return [(s.robot_action, s.human_action, s.info, s.next_state) for s in record.trace]


def test_the_same_trial_meets_the_same_arrivals_and_outcomes():
    """For a fixed joint-action sequence, trial i gives the same trajectory (arrivals,
    human drift and failures, robot slips) whichever allocator plays it and whatever
    that allocator draws from its own stream; other trials differ."""
    model = ConveyorModel(ConveyorConfig(n=5, horizon=30))
    n = model.n
    script = [(f"goto_{k % n}", f"goto_{(k + 2) % n}") for k in range(7)] + [
        ("pickup", "pickup"),
        ("goto_drop", "rest"),
        ("putdown", "goto_0"),
    ]
    spec = parse(SMALL)
    tasks = [t for t in plan(spec) if t.scenario == "n9"]
    traces = {}
    for task in tasks:
        quiet = Scripted(model, script=script, noise=0)
        noisy = Scripted(model, script=script, noise=3 + task.trial)
        traces[task.key] = _trace(model, quiet if task.allocator == "Greedy" else noisy, task.seed)
    for i in range(spec.trials):
        assert traces["n9", "Greedy", i] == traces["n9", "Heuristic", i]
    assert traces["n9", "Greedy", 0] != traces["n9", "Greedy", 1]


def test_the_allocators_stream_is_its_own():
    """A random allocator's draws come from the trial's allocator stream: the same trial
    seed repeats its choices, another seed changes them."""
    model = ConveyorModel(ConveyorConfig(n=5, horizon=10))
    from taskstream.allocators import RandomAllocator

    def actions(seed):
        record = run_episode(model, RandomAllocator(model), "paper", seed=seed, trace=True)
        return [(s.robot_action, s.human_action) for s in record.trace]

    assert actions(5) == actions(5)
    assert actions(5) != actions(6)
    assert np.unique([a for pair in actions(5) for a in pair]).size > 1
