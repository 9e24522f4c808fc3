"""`ConveyorModel.step`: its draws follow `transitions`, its events tell the truth, and the
invariants of docs/scenario.md hold along random play."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit
from scipy.stats import chisquare

from taskstream.conveyor import (
    ConveyorConfig,
    ConveyorModel,
    ConveyorState,
    HumanState,
    RobotState,
    kernel,
)
from taskstream.conveyor.state import validate_state
from tests import reference
from tests.strategies import SIZES, configs, random_play, states

#: The chi-square tests use fixed seeds, so they are deterministic; each passes if its
#: p-value exceeds this level (a correct sampler fails one with probability 1e-4).
SIGNIFICANCE = 1e-4
DRAWS = 30000

CASES = [
    # (config, state, robot action, human action)
    (ConveyorConfig(n=5), ConveyorState.initial(5), "goto_2", "goto_2"),
    (
        ConveyorConfig(n=5, lr_bias=4),
        ConveyorState(
            belt=(1, 1, 0, 1, 1),
            human=HumanState(pos=3, has_box=False, tiredness=3.2, time_since_rest=8),
            robot=RobotState(pos=4, has_box=False),
            time_step=8,
        ),
        "goto_3",
        "pickup",
    ),
    (
        ConveyorConfig(n=3, p_arrival=0.3, robot_accuracy=0.6, human_follow_prob=0.2),
        ConveyorState(
            belt=(1, 0, 1),
            human=HumanState(pos="drop", has_box=True, tiredness=4.0, time_since_rest=40),
            robot=RobotState(pos=1, has_box=True),
            packed=2,
            time_step=12,
        ),
        "goto_drop",
        "goto_1",
    ),
    (
        ConveyorConfig(n=2),
        ConveyorState(
            belt=(1, 1),
            human=HumanState(pos=1, has_box=False, tiredness=3.5, time_since_rest=2),
            robot=RobotState(pos="drop", has_box=True),
            packed=1,
            time_step=4,
        ),
        "goto_1",
        "rest",
    ),
]


@pytest.mark.parametrize("case", range(len(CASES)))
def test_sampler_matches_transitions_chi_square(case):
    config, state, ra, ha = CASES[case]
    model = ConveyorModel(config)
    exact = {s: p for p, s, _ in model.transitions(state, ra, ha)}
    rng = np.random.default_rng(1000 + case)
    counts = dict.fromkeys(exact, 0)
    for _ in range(DRAWS):
        nxt, _, _ = model.step(state, ra, ha, rng)
        assert nxt in counts, f"sampled a next state that transitions does not list: {nxt}"
        counts[nxt] += 1
    assert len(exact) > 2
    observed = np.array([counts[s] for s in exact], dtype=float)
    expected = np.array([exact[s] * DRAWS for s in exact])
    assert expected.min() >= 5, "a category too small for the chi-square approximation"
    result = chisquare(observed, expected)
    assert result.pvalue > SIGNIFICANCE, (result, observed, expected)


def test_the_chi_square_check_can_fail():
    """A sampler of another distribution (the robot's accuracy 0.7, not 0.8) is caught."""
    config, state, ra, ha = CASES[0]
    exact = {s: p for p, s, _ in ConveyorModel(config).transitions(state, ra, ha)}
    wrong = ConveyorModel(ConveyorConfig(n=5, robot_accuracy=0.7))
    rng = np.random.default_rng(1000)
    counts = dict.fromkeys(exact, 0)
    for _ in range(DRAWS):
        counts[wrong.step(state, ra, ha, rng)[0]] += 1
    observed = [counts[s] for s in exact]
    assert chisquare(observed, [exact[s] * DRAWS for s in exact]).pvalue < SIGNIFICANCE


@pytest.mark.parametrize("arrival", [0, 1])
def test_a_fixed_arrival_is_obeyed(arrival):
    model = ConveyorModel(ConveyorConfig(n=4))
    rng = np.random.default_rng(5)
    for _ in range(50):
        nxt, _, info = model.step(model.initial_state(), "rest", "rest", rng, arrival=arrival)
        assert nxt.belt[-1] == arrival and info.arrived == bool(arrival)


def test_step_rejects_a_bad_rng_and_a_bad_arrival():
    model = ConveyorModel(ConveyorConfig(n=4))
    with pytest.raises(TypeError, match="rng"):
        model.step(model.initial_state(), "rest", "rest", 0)
    for bad in (2, 0.5, "1"):
        with pytest.raises(ValueError, match="arrival"):
            model.step(model.initial_state(), "rest", "rest", np.random.default_rng(0), arrival=bad)
        with pytest.raises(ValueError, match="arrival"):
            model.transitions(model.initial_state(), "rest", "rest", arrival=bad)


@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_draws_per_step_do_not_depend_on_the_actions(data):
    """The same generator state whatever the actions: paired comparisons stay paired."""
    config = data.draw(configs())
    s = data.draw(states(config))
    model = ConveyorModel(config)
    seed = data.draw(st.integers(0, 2**32 - 1))
    after = set()
    for ra, ha in [(0, 0), (config.n, config.n + 3), (config.n + 1, config.n - 1)]:
        rng = np.random.default_rng(seed)
        model.step(s, ra, ha, rng)
        after.add(rng.random())
    assert len(after) == 1


@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_sampled_steps_and_their_events_are_possible(data):
    """Each sampled (next state, collision, failure) has positive probability by the rules, and
    the other events agree with the change of state."""
    config = data.draw(configs())
    s = data.draw(states(config))
    model = ConveyorModel(config)
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    ra, ha = data.draw(st.integers(0, config.n + 3)), data.draw(st.integers(0, config.n + 3))
    nxt, r, info = model.step(s, ra, ha, rng)
    possible = [
        (collision, failed)
        for p, t, collision, failed in reference.step_events(config, s, ra, ha)
        if t == nxt and p > 0
    ]
    assert (info.collision, info.human_failed) in possible
    assert r == pytest.approx(reference.reward(config, nxt), abs=1e-12)
    assert info.delivered == nxt.packed - s.packed
    assert info.box_lost == (nxt.missed - s.missed == 1)
    assert info.arrived == (nxt.belt[-1] == 1)
    assert info.human_picked == (not s.human.has_box and nxt.human.has_box)
    assert info.robot_picked == (not s.robot.has_box and nxt.robot.has_box)
    assert info.human_delivered == (s.human.has_box and not nxt.human.has_box)
    rest = config.n + 3
    assert info.human_rested == (ha == rest and not info.human_failed)
    assert not (info.human_failed and info.human_rested)


@settings(max_examples=40, deadline=None)
@given(n=st.sampled_from(SIZES), seed=st.integers(0, 2**32 - 1))
def test_invariants_along_random_play(n, seed):
    """No shared location, every step; boxes conserved: arrived = packed + missed + belt + held."""
    model = ConveyorModel(ConveyorConfig(n=n, lr_bias=seed % n))
    rng = np.random.default_rng(seed)
    s = model.initial_state()
    arrived = 0
    for t in range(1, 61):
        ra, ha = (int(a) for a in rng.integers(model.n_actions, size=2))
        s, _, info = model.step(s, ra, ha, rng)
        arrived += info.arrived
        validate_state(s, model.config)  # includes: the agents never share a location
        assert s.human.pos != s.robot.pos
        assert s.time_step == t
        held = int(s.human.has_box) + int(s.robot.has_box)
        assert arrived == s.packed + s.missed + sum(s.belt) + held


@settings(max_examples=30, deadline=None)
@given(n=st.sampled_from(SIZES), seed=st.integers(0, 2**32 - 1), steps=st.integers(0, 40))
def test_reachable_transitions_sum_to_one_and_keep_agents_apart(n, seed, steps):
    model = ConveyorModel(ConveyorConfig(n=n))
    rng = np.random.default_rng(seed)
    s = random_play(model, rng, steps)
    for ra, ha in rng.integers(model.n_actions, size=(15, 2)):
        rows = model.transitions(s, int(ra), int(ha))
        assert sum(p for p, _, _ in rows) == pytest.approx(1.0, abs=1e-12)
        for _, nxt, _ in rows:
            assert nxt.human.pos != nxt.robot.pos
            validate_state(nxt, model.config)


@njit
def _draws_both_ways(highs, mine, theirs):
    """Each bound's draw by `kernel.draw_below` from `mine` and by `Generator.integers`
    from `theirs`; then one uniform from each (whether the streams stay aligned)."""
    out = np.empty((2, highs.shape[0] + 1))
    for i in range(highs.shape[0]):
        out[0, i] = kernel.draw_below(mine, highs[i])
        out[1, i] = theirs.integers(0, highs[i])
    out[0, -1] = mine.random()
    out[1, -1] = theirs.random()
    return out


@pytest.mark.parametrize("seed", [0, 1, 2024])
def test_draw_below_is_integers_draw_for_draw(seed):
    # Bounds 1 (no draw at all), small ones like the searches', and one past 2**31.
    highs = np.array([1, 2, 3, 5, 1, 9, 81, 289, 7, 2**31 + 5, 1, 4] * 50, dtype=np.int64)
    rngs = np.random.default_rng(seed), np.random.default_rng(seed)
    mine, theirs = _draws_both_ways(highs, *rngs)
    assert np.array_equal(mine, theirs)
    assert mine[:-1].max() > 2**30  # the large bound was drawn from, not clipped
