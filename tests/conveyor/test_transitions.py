"""`ConveyorModel.transitions`: hand-worked cases of docs/scenario.md, and exact agreement with
the plain reading in tests/reference.py on many generated states."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from taskstream.conveyor import ConveyorConfig, ConveyorModel, ConveyorState, HumanState, RobotState
from taskstream.conveyor.config import MAX_BELT_LENGTH
from tests import reference
from tests.strategies import SIZES, assert_same_distribution, configs, random_play, states

TOL = 1e-12
N5 = ConveyorModel(ConveyorConfig(n=5))
A5 = {name: i for i, name in enumerate(N5.action_names)}


def dist(model, state, robot, human, arrival=0):
    """{next state: probability} of the model, merged rows kept apart to check merging."""
    rows = model.transitions(state, robot, human, arrival=arrival)
    out = {}
    for p, s, _ in rows:
        assert s not in out, f"next state listed twice: {s}"
        if p > 0:
            out[s] = p
    return out


def marginal(d, getter):
    out = {}
    for s, p in d.items():
        out[getter(s)] = out.get(getter(s), 0.0) + p
    return out


def state(
    n=5,
    belt=None,
    hpos="human_home",
    hbox=False,
    tired=0.0,
    since=0,
    rpos="robot_home",
    rbox=False,
    packed=0,
    missed=0,
    t=0,
):
    return ConveyorState(
        belt=tuple(belt) if belt is not None else (0,) * n,
        human=HumanState(pos=hpos, has_box=hbox, tiredness=tired, time_since_rest=since),
        robot=RobotState(pos=rpos, has_box=rbox),
        packed=packed,
        missed=missed,
        time_step=t,
    )


def assert_probs(got: dict, expected: dict):
    assert set(got) == set(expected), (
        f"outcomes {sorted(got, key=str)} != {sorted(expected, key=str)}"
    )
    for k, p in expected.items():
        assert got[k] == pytest.approx(float(p), abs=TOL), f"P({k}) = {got[k]}, expected {p}"


# --- the human's drift -------------------------------------------------------------------


def test_paper_example_goto_2_with_lr_bias_0():
    d = dist(N5, N5.initial_state(), "rest", "goto_2")
    assert_probs(
        marginal(d, lambda s: s.human.pos),
        {2: Fraction(2, 3), 1: Fraction(1, 6), 0: Fraction(1, 6)},
    )
    assert len(d) == 3


def test_drift_towards_a_high_lr_bias():
    model = ConveyorModel(ConveyorConfig(n=5, lr_bias=4))
    d = dist(model, model.initial_state(), "rest", "goto_1")
    expected = {1: Fraction(5, 8), 2: Fraction(1, 8), 3: Fraction(1, 8), 4: Fraction(1, 8)}
    assert_probs(marginal(d, lambda s: s.human.pos), expected)


def test_goto_the_lr_bias_cell_is_certain():
    model = ConveyorModel(ConveyorConfig(n=5, lr_bias=3))
    d = dist(model, state(hpos=0), "rest", "goto_3")
    assert_probs(marginal(d, lambda s: s.human.pos), {3: 1})


def test_drift_with_a_different_follow_probability():
    model = ConveyorModel(ConveyorConfig(n=5, human_follow_prob=0.7))
    d = dist(model, state(hpos="drop"), "rest", "goto_1")
    assert_probs(marginal(d, lambda s: s.human.pos), {1: 0.7 + 0.15, 0: 0.15})


# --- the robot's motor noise -------------------------------------------------------------


@pytest.mark.parametrize(
    ("n", "target", "expected"),
    [
        (5, 2, {2: 0.8, 1: 0.1, 3: 0.1}),
        (5, 0, {0: 0.9, 1: 0.1}),
        (5, 4, {4: 0.9, 3: 0.1}),
        (2, 0, {0: 0.9, 1: 0.1}),
        (2, 1, {1: 0.9, 0: 0.1}),
        (1, 0, {0: 1.0}),
    ],
)
def test_robot_noise_and_the_belt_ends(n, target, expected):
    model = ConveyorModel(ConveyorConfig(n=n))
    d = dist(model, state(n=n), target, "rest")
    assert_probs(marginal(d, lambda s: s.robot.pos), expected)


def test_robot_noise_with_another_accuracy():
    model = ConveyorModel(ConveyorConfig(n=5, robot_accuracy=0.6))
    d = dist(model, state(), 0, "rest")
    assert_probs(marginal(d, lambda s: s.robot.pos), {0: 0.8, 1: 0.2})


def test_robot_chores_are_deterministic():
    s = state(belt=(0, 0, 1, 0, 0), rpos=2)
    d = dist(N5, s, "pickup", "rest")
    assert len(d) == 1
    (nxt,) = d
    assert nxt.robot == RobotState(pos=2, has_box=True)
    assert nxt.belt == (0, 0, 0, 0, 0)
    d = dist(N5, state(rpos=2, rbox=True), "goto_drop", "rest")
    assert [s.robot for s in d] == [RobotState(pos="drop", has_box=True)]
    d = dist(N5, state(rpos="drop", rbox=True, packed=4, t=7), "putdown", "rest")
    assert [(s.robot, s.packed) for s in d] == [(RobotState(pos="drop", has_box=False), 5)]


# --- tiredness, failure and rest ---------------------------------------------------------


def test_tired_human_fails_a_pickup():
    s = state(belt=(0, 0, 0, 1, 0), hpos=3, tired=2.0, since=5)
    d = dist(N5, s, "rest", "pickup")
    tired = 4.0 * (1.0 - math.exp(-0.2 * 6))
    failed = state(belt=(0, 0, 1, 0, 0), hpos=3, tired=tired, since=6, t=1)
    picked = state(belt=(0, 0, 0, 0, 0), hpos=3, hbox=True, tired=tired, since=6, t=1)
    assert set(d) == {failed, picked}
    assert d[failed] == pytest.approx(0.2, abs=TOL)
    assert d[picked] == pytest.approx(0.8, abs=TOL)


def test_failure_keeps_the_position_of_a_goto():
    s = state(hpos=4, tired=4.0, since=30)
    d = dist(N5, s, "rest", "goto_0")
    # goto_0 with lr_bias 0 is certain when it acts; it fails with 4 / 10.
    assert_probs(marginal(d, lambda s: s.human.pos), {4: 0.4, 0: 0.6})


def test_failure_divisor_is_a_parameter():
    model = ConveyorModel(ConveyorConfig(n=5, failure_divisor=8.0))
    d = dist(model, state(hpos=4, tired=2.0, since=3), "rest", "goto_0")
    assert_probs(marginal(d, lambda s: s.human.pos), {4: 0.25, 0: 0.75})


def test_rest_recovers_three_and_a_failed_rest_nothing():
    s = state(hpos=1, tired=3.5, since=9)
    d = dist(N5, s, "rest", "rest")
    rested = state(hpos=1, tired=0.5, since=0, t=1)
    failed = state(hpos=1, tired=4.0 * (1.0 - math.exp(-0.2 * 10)), since=10, t=1)
    assert set(d) == {rested, failed}
    assert d[failed] == pytest.approx(0.35, abs=TOL)
    assert d[rested] == pytest.approx(0.65, abs=TOL)


def test_rest_floors_tiredness_at_zero():
    d = dist(N5, state(hpos=1, tired=2.0, since=4), "rest", "rest")
    assert marginal(d, lambda s: (s.human.tiredness, s.human.time_since_rest))[(0.0, 0)] == (
        pytest.approx(0.8, abs=TOL)
    )


def test_the_step_after_a_rest_gives_the_same_tiredness_whatever_it_was():
    for tired in (0.0, 0.4, 1.0):
        d = dist(N5, state(hpos=1, tired=tired, since=0), "rest", "goto_1")
        tiredness = [s.human.tiredness for s in d]
        assert tiredness == pytest.approx([4.0 * (1 - math.exp(-0.2))] * len(d), abs=TOL)
        assert {s.human.time_since_rest for s in d} == {1}


def test_fatigue_follows_time_since_rest():
    model = ConveyorModel(
        ConveyorConfig(n=3, max_tiredness=2.0, fatigue_rate=0.5, failure_divisor=5.0)
    )
    d = dist(model, state(n=3, hpos=0, since=3), "rest", "goto_0")
    tiredness = [s.human.tiredness for s in d]
    assert tiredness == pytest.approx([2.0 * (1 - math.exp(-0.5 * 4))] * len(d), abs=TOL)


# --- collisions --------------------------------------------------------------------------


def test_collision_sends_the_robot_home_and_undoes_its_pickup():
    model = ConveyorModel(ConveyorConfig(n=5, lr_bias=3))  # the human's goto_3 is certain
    s = state(belt=(0, 0, 0, 1, 0), hpos=2, rpos=3)
    d = dist(model, s, "pickup", "goto_3")
    assert len(d) == 1
    (nxt,) = d
    assert nxt.human.pos == 3
    assert nxt.robot == RobotState(pos="robot_home", has_box=False)
    assert nxt.belt == (0, 0, 1, 0, 0)  # the box was not picked; it moved on


def test_collision_robot_keeps_its_box_and_its_putdown_is_undone():
    s = state(hpos=1, rpos="drop", rbox=True, packed=2, t=5)
    d = dist(N5, s, "putdown", "goto_drop")
    (nxt,) = d
    assert nxt.robot == RobotState(pos="robot_home", has_box=True)
    assert nxt.human.pos == "drop"
    assert nxt.packed == 2


def test_collision_on_a_noisy_goto_only_for_the_colliding_outcome():
    s = state(hpos=2, rpos="drop", rbox=True)
    d = dist(N5, s, "goto_3", "pickup")  # the human stays at 2 (no box, so nothing happens)
    robot = marginal(d, lambda s: s.robot)
    assert_probs(
        robot,
        {
            RobotState(3, True): 0.8,
            RobotState(4, True): 0.1,
            RobotState("robot_home", True): 0.1,  # its tentative 2 met the human
        },
    )


def test_human_pickup_stands_when_the_robot_collides():
    s = state(belt=(0, 1, 0, 0, 0), hpos=1, rpos=3)
    model = ConveyorModel(ConveyorConfig(n=5, robot_accuracy=0.0))
    d = dist(model, s, "goto_2", "pickup")  # the robot reaches 1 or 3, never 2
    assert_probs(
        marginal(d, lambda s: (s.robot.pos, s.human.has_box, s.belt)),
        {("robot_home", True, (0, 0, 0, 0, 0)): 0.5, (3, True, (0, 0, 0, 0, 0)): 0.5},
    )


def test_swapping_cells_is_no_collision():
    model = ConveyorModel(ConveyorConfig(n=5, lr_bias=2, robot_accuracy=1.0))
    d = dist(model, state(hpos=1, rpos=2), "goto_1", "goto_2")
    (nxt,) = d
    assert (nxt.human.pos, nxt.robot.pos) == (2, 1)


def test_human_failure_to_leave_makes_the_robot_collide():
    model = ConveyorModel(ConveyorConfig(n=5, robot_accuracy=1.0))
    d = dist(model, state(hpos=2, tired=4.0, since=40, rpos=1), "goto_2", "goto_0")
    # acts (0.6): human to 0, robot reaches 2; fails (0.4): human stays at 2, robot sent home
    assert_probs(
        marginal(d, lambda s: (s.human.pos, s.robot.pos)), {(0, 2): 0.6, (2, "robot_home"): 0.4}
    )


# --- the belt ----------------------------------------------------------------------------


def test_belt_shifts_left_loses_cell_0_and_gets_an_arrival():
    s = state(belt=(1, 0, 1, 1, 0), missed=3)
    (nxt,) = dist(N5, s, "rest", "rest", arrival=1)
    assert nxt.belt == (0, 1, 1, 0, 1)
    assert nxt.missed == 4
    (nxt,) = dist(N5, s, "rest", "rest", arrival=0)
    assert nxt.belt == (0, 1, 1, 0, 0)


def test_arrival_is_bernoulli_p_by_default():
    d = dist(N5, N5.initial_state(), "rest", "rest", arrival=None)
    assert_probs(marginal(d, lambda s: s.belt[-1]), {1: 0.8, 0: 0.2})
    model = ConveyorModel(ConveyorConfig(n=5, p_arrival=0.3))
    d = dist(model, model.initial_state(), "rest", "rest", arrival=None)
    assert_probs(marginal(d, lambda s: s.belt[-1]), {1: 0.3, 0: 0.7})


def test_a_box_picked_at_cell_0_is_not_lost():
    s = state(belt=(1, 1, 0, 0, 0), hpos=0)
    (nxt,) = dist(N5, s, "rest", "pickup")
    assert nxt.missed == 0 and nxt.human.has_box
    assert nxt.belt == (1, 0, 0, 0, 0)


def test_both_agents_pick_in_one_step():
    s = state(belt=(1, 0, 1, 0, 1), hpos=4, rpos=0)
    (nxt,) = dist(N5, s, "pickup", "pickup")
    assert nxt.belt == (0, 1, 0, 0, 0) and nxt.missed == 0
    assert nxt.human.has_box and nxt.robot.has_box


def test_one_cell_belt():
    model = ConveyorModel(ConveyorConfig(n=1))
    (nxt,) = dist(model, state(n=1, belt=(1,)), "rest", "rest", arrival=1)
    assert nxt.belt == (1,) and nxt.missed == 1


def test_a_failed_precondition_has_no_effect():
    s = state(belt=(0, 0, 0, 0, 0), hpos=2, rpos="drop")
    (nxt,) = dist(N5, s, "putdown", "pickup")
    assert (nxt.human.pos, nxt.human.has_box, nxt.robot.pos, nxt.robot.has_box) == (
        2,
        False,
        "drop",
        False,
    )
    assert nxt.packed == 0 and nxt.time_step == 1


# --- rewards -----------------------------------------------------------------------------


def test_reward_counts_packed_so_far_over_t():
    s = state(rpos="drop", rbox=True, packed=2, t=3)
    ((p, nxt, r),) = N5.transitions(s, "putdown", "rest", arrival=0)
    assert nxt.packed == 3 and nxt.time_step == 4
    assert r == pytest.approx(-1 + 10 * 3 / 4, abs=TOL)
    assert N5.reward(nxt) == pytest.approx(6.5, abs=TOL)


def test_reward_with_other_scales():
    model = ConveyorModel(ConveyorConfig(n=3, step_cost=2.0, delivery_reward=4.0))
    s = state(n=3, hpos="drop", hbox=True, rpos=0, packed=1, t=1)
    rows = model.transitions(s, "rest", "putdown", arrival=0)
    assert [(nxt.packed, r) for _, nxt, r in rows] == [(2, pytest.approx(-2 + 4 * 2 / 2, abs=TOL))]


def test_initial_step_reward():
    for _, _, r in N5.transitions(N5.initial_state(), "goto_2", "goto_2"):
        assert r == pytest.approx(-1.0, abs=TOL)


# --- agreement with the reference ---------------------------------------------------------


def check_all_joint_actions(model: ConveyorModel, s: ConveyorState, arrival=None, actions=None):
    k = model.n_actions
    pairs = actions if actions is not None else [(ra, ha) for ra in range(k) for ha in range(k)]
    for ra, ha in pairs:
        rows = model.transitions(s, ra, ha, arrival=arrival)
        ref = reference.step_distribution(model.config, s, ra, ha, arrival)
        assert sum(ref.values()) == 1  # exact fractions
        assert_same_distribution(rows, ref)
        for _, nxt, r in rows:
            assert r == pytest.approx(reference.reward(model.config, nxt), abs=TOL)


_EXAMPLES = {1: 100, 2: 100, 3: 80, 5: 50, 9: 25}


@pytest.mark.parametrize("n", SIZES)
def test_transitions_equal_the_reference_default_rates(n):
    @settings(
        max_examples=_EXAMPLES[n], deadline=None, suppress_health_check=[HealthCheck.too_slow]
    )
    @given(data=st.data())
    def run(data):
        config = data.draw(configs(n=n, default_rates=True))
        s = data.draw(states(config))
        check_all_joint_actions(ConveyorModel(config), s)

    run()


@pytest.mark.parametrize("n", SIZES)
def test_transitions_equal_the_reference_other_configs(n):
    @settings(
        max_examples=_EXAMPLES[n], deadline=None, suppress_health_check=[HealthCheck.too_slow]
    )
    @given(data=st.data())
    def run(data):
        config = data.draw(configs(n=n))
        s = data.draw(states(config))
        arrival = data.draw(st.sampled_from([None, 0, 1]))
        check_all_joint_actions(ConveyorModel(config), s, arrival)

    run()


@settings(max_examples=30, deadline=None)
@given(n=st.sampled_from(SIZES), seed=st.integers(0, 2**32 - 1), steps=st.integers(0, 40))
def test_transitions_equal_the_reference_on_reachable_states(n, seed, steps):
    model = ConveyorModel(ConveyorConfig(n=n, lr_bias=seed % n))
    rng = np.random.default_rng(seed)
    s = random_play(model, rng, steps)
    pairs = [tuple(int(a) for a in rng.integers(model.n_actions, size=2)) for _ in range(20)]
    check_all_joint_actions(model, s, actions=pairs)


@pytest.mark.parametrize("n", [13, MAX_BELT_LENGTH])
def test_transitions_equal_the_reference_on_long_belts(n):
    """The belt's bit mask at its longest: a sample of joint actions, with every goto to
    the ends and every chore."""

    @settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(data=st.data())
    def run(data):
        config = data.draw(configs(n=n))
        s = data.draw(states(config))
        special = [0, 1, n - 2, n - 1, n, n + 1, n + 2, n + 3]
        pairs = [(ra, ha) for ra in special for ha in special]
        pairs += [tuple(data.draw(st.integers(0, n + 3)) for _ in range(2)) for _ in range(20)]
        check_all_joint_actions(
            ConveyorModel(config), s, data.draw(st.sampled_from([None, 1])), pairs
        )

    run()
