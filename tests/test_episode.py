"""`run_episode`: the score identity of docs/scenario.md, determinism under a seed, common random
numbers across allocators, and a record that agrees with its trace."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from taskstream import ConveyorConfig, ConveyorModel, ConveyorState, make_allocator, run_episode
from taskstream.allocators import Allocator
from taskstream.conveyor import PAPER_SEQUENCE
from taskstream.episode import trial_streams
from tests import reference

ALLOCATORS = ("random", "heuristic", "greedy")


class Scripted:
    """Plays a fixed sequence of joint actions, using no randomness."""

    def __init__(self, joint_actions):
        self.joint_actions = list(joint_actions)
        self.t = 0

    def reset(self, seed=None):
        self.t = 0

    def act(self, state):
        joint = self.joint_actions[self.t]
        self.t += 1
        return joint


class NoisyScripted(Allocator):
    """The same fixed sequence, but drawing from its own generator at every decision."""

    def __init__(self, model, joint_actions, seed=None):
        self.joint_actions = list(joint_actions)
        self.t = 0
        super().__init__(model, seed)

    def act(self, state):
        self.rng.random(17)
        joint = self.joint_actions[self.t]
        self.t += 1
        return self.model.action_name(joint[0]), joint[1]


@settings(max_examples=40, deadline=None)
@given(
    allocator=st.sampled_from(ALLOCATORS),
    n=st.sampled_from([1, 2, 3, 5, 9]),
    horizon=st.integers(1, 40),
    seed=st.integers(0, 2**31),
    arrivals=st.sampled_from(["bernoulli", "paper"]),
)
def test_total_reward_is_spec_identity(allocator, n, horizon, seed, arrivals):
    if arrivals == "paper":
        horizon = min(horizon, len(PAPER_SEQUENCE))
    model = ConveyorModel(ConveyorConfig(n=n, horizon=horizon))
    record = run_episode(model, make_allocator(allocator, model), arrivals, seed=seed, trace=True)
    assert len(record.deliveries) == horizon == record.steps
    assert sum(record.deliveries) == record.packed
    assert record.total_reward == pytest.approx(
        reference.episode_score(record.deliveries, horizon), abs=1e-9
    )
    assert record.total_reward == pytest.approx(sum(s.reward for s in record.trace), abs=1e-9)


def test_score_identity_with_other_reward_scales():
    model = ConveyorModel(ConveyorConfig(n=3, horizon=25, step_cost=0.5, delivery_reward=3.0))
    record = run_episode(model, make_allocator("heuristic", model), "bernoulli", seed=4)
    assert record.packed > 0
    assert record.total_reward == pytest.approx(
        reference.episode_score(record.deliveries, 25, step_cost=0.5, delivery_reward=3.0),
        abs=1e-9,
    )


@pytest.mark.parametrize("allocator", ALLOCATORS)
def test_paper_heuristic_episode_delivers(allocator):
    """A sanity figure: the chores-first rules pack boxes; the identity holds at H = 30."""
    model = ConveyorModel(ConveyorConfig(n=5))
    record = run_episode(model, make_allocator(allocator, model), "paper", seed=0)
    assert record.arrived == PAPER_SEQUENCE.count("1") == 26
    assert record.total_reward == pytest.approx(
        reference.episode_score(record.deliveries, 30), abs=1e-9
    )
    if allocator != "random":
        assert record.packed >= 3


@settings(max_examples=20, deadline=None)
@given(allocator=st.sampled_from(ALLOCATORS), n=st.sampled_from([2, 5]), seed=st.integers(0, 2**31))
def test_trace_chains_and_every_step_is_possible(allocator, n, seed):
    model = ConveyorModel(ConveyorConfig(n=n, horizon=20))
    record = run_episode(
        model, make_allocator(allocator, model), "bernoulli", seed=seed, trace=True
    )
    trace = record.trace
    assert trace[0].state == model.initial_state()
    for before, after in zip(trace, trace[1:], strict=False):
        assert before.next_state == after.state
    for step in trace:
        ra, ha = model.action_index(step.robot_action), model.action_index(step.human_action)
        dist = reference.step_distribution(
            model.config, step.state, ra, ha, arrival=int(step.info.arrived)
        )
        assert step.next_state in dist, f"an impossible step: {step}"
        assert step.reward == pytest.approx(reference.reward(model.config, step.next_state))
    last = trace[-1].next_state
    held = int(last.human.has_box) + int(last.robot.has_box)
    assert record.arrived == record.packed + record.missed + sum(last.belt) + held
    assert record.arrived == sum(s.info.arrived for s in trace)
    assert record.collisions == sum(s.info.collision for s in trace)
    assert record.human_failures == sum(s.info.human_failed for s in trace)
    assert record.human_rests == sum(s.human_action == "rest" for s in trace)
    assert record.robot_rests == sum(s.robot_action == "rest" for s in trace)
    assert record.rests == record.human_rests + record.robot_rests
    assert record.deliveries == tuple(s.info.delivered for s in trace)
    assert (record.packed, record.missed) == (last.packed, last.missed)


@pytest.mark.parametrize("allocator", ALLOCATORS)
def test_same_seed_same_trajectory(allocator):
    model = ConveyorModel(ConveyorConfig(n=5))
    runs = [
        run_episode(model, make_allocator(allocator, model), "bernoulli", seed=seed, trace=True)
        for seed in (7, 7, 8)
    ]
    assert runs[0].trace == runs[1].trace
    assert runs[0].metrics() | {"decision_seconds": 0} == runs[1].metrics() | {
        "decision_seconds": 0
    }
    assert runs[0].trace != runs[2].trace


def test_a_reused_allocator_is_reset_by_the_seed():
    model = ConveyorModel(ConveyorConfig(n=5))
    allocator = make_allocator("random", model, seed=123)
    first = run_episode(model, allocator, "bernoulli", seed=3, trace=True)
    second = run_episode(model, allocator, "bernoulli", seed=3, trace=True)
    assert first.trace == second.trace


def test_same_seed_same_arrivals_for_different_allocators():
    model = ConveyorModel(ConveyorConfig(n=5))
    arrivals = {
        name: tuple(
            s.info.arrived
            for s in run_episode(
                model, make_allocator(name, model), "bernoulli", seed=11, trace=True
            ).trace
        )
        for name in ALLOCATORS
    }
    assert len(set(arrivals.values())) == 1
    other = run_episode(model, make_allocator("random", model), "bernoulli", seed=12, trace=True)
    assert tuple(s.info.arrived for s in other.trace) != arrivals["random"]


@pytest.mark.parametrize("seed", [0, 5, 99])
def test_common_random_numbers_with_a_fixed_action_sequence(seed):
    """Two allocators that play the same actions, one of them drawing from its own stream,
    meet the same arrivals and outcomes: their trajectories are equal."""
    model = ConveyorModel(ConveyorConfig(n=5, horizon=30))
    rng = np.random.default_rng(seed)
    joint = [tuple(int(a) for a in rng.integers(model.n_actions, size=2)) for _ in range(30)]
    plain = run_episode(model, Scripted(joint), "bernoulli", seed=seed, trace=True)
    noisy = run_episode(model, NoisyScripted(model, joint), "bernoulli", seed=seed, trace=True)
    assert plain.trace == noisy.trace
    assert plain.total_reward == noisy.total_reward


def test_outcome_stream_does_not_depend_on_the_actions():
    """Different action sequences still see the same arrivals under one seed."""
    model = ConveyorModel(ConveyorConfig(n=5, horizon=30))
    rests = [("rest", "rest")] * 30
    gotos = [("goto_1", "goto_3")] * 30
    a = run_episode(model, Scripted(rests), "bernoulli", seed=2, trace=True)
    b = run_episode(model, Scripted(gotos), "bernoulli", seed=2, trace=True)
    assert [s.info.arrived for s in a.trace] == [s.info.arrived for s in b.trace]


def test_trial_streams_are_reproducible_and_distinct():
    a1, o1, s1 = trial_streams(42)
    a2, o2, s2 = trial_streams(42)
    assert a1.random() == a2.random() and o1.random() == o2.random() and s1 == s2
    a3, o3, s3 = trial_streams(43)
    assert s3 != s1
    arrivals, outcomes, _ = trial_streams(42)
    assert arrivals.random() != outcomes.random()


def test_fixed_arrivals_are_played():
    model = ConveyorModel(ConveyorConfig(n=5, horizon=6))
    record = run_episode(model, Scripted([("rest", "rest")] * 6), "101100", seed=0, trace=True)
    assert [int(s.info.arrived) for s in record.trace] == [1, 0, 1, 1, 0, 0]
    # the first box reached cell 0 at step 5 and fell off at step 6
    assert record.trace[-1].next_state.belt == (0, 1, 1, 0, 0)
    assert record.missed == 1 and record.arrived == 3


def test_start_state_and_relative_counts():
    model = ConveyorModel(ConveyorConfig(n=3, horizon=2))
    start = ConveyorState(belt=(0, 0, 0), packed=5, missed=4, time_step=10)
    record = run_episode(model, Scripted([("rest", "rest")] * 2), "11", seed=0, start=start)
    assert (record.packed, record.missed) == (0, 0)
    assert record.total_reward == pytest.approx((-1 + 10 * 5 / 11) + (-1 + 10 * 5 / 12))


def test_bad_inputs():
    model = ConveyorModel(ConveyorConfig(n=3))
    for bad in (0, -1, 2.5, True):
        with pytest.raises(ValueError, match="^horizon"):
            run_episode(model, Scripted([]), "paper", seed=0, horizon=bad)
    with pytest.raises(TypeError, match="act"):
        run_episode(model, object(), "paper", seed=0)
    with pytest.raises(ValueError, match="allocator .* returned"):
        run_episode(model, Scripted([("fly", "rest")]), "paper", seed=0)
    with pytest.raises(ValueError, match="allocator .* returned"):
        run_episode(model, Scripted(["rest"]), "paper", seed=0)
    with pytest.raises(ValueError, match="^arrivals"):
        run_episode(model, Scripted([("rest", "rest")] * 31), "paper", seed=0, horizon=31)
    with pytest.raises(ValueError, match="^arrivals"):
        run_episode(model, Scripted([]), "sometimes", seed=0)


def test_an_observer_on_a_bursty_stream_sees_the_regime_a_full_state_allocator_sees():
    bursty = {"process": "bursty", "calm": 0.4, "busy": 1.0, "to_busy": 0.2, "to_calm": 0.1}
    model = ConveyorModel(ConveyorConfig(n=3, planner_arrivals=bursty))
    seen, full = [], []

    class Observer:
        observes = True

        def act(self, observation):
            seen.append(observation.regime)
            return ("rest", "rest")

    class Full:
        def act(self, state):
            full.append(state.regime)
            return ("rest", "rest")

    run_episode(model, Observer(), bursty, seed=1)
    run_episode(model, Full(), bursty, seed=1)
    assert len(set(full)) == 2  # the regime changes in this trial
    assert seen == full
