"""Schedules against their tables, and the small expression language's limits."""

from __future__ import annotations

import json

import numpy as np
import pytest

from taskstream.conveyor import (
    BernoulliArrivals,
    ScheduleArrivals,
    arrivals_text,
    make_arrivals,
)
from taskstream.conveyor.arrivals import PLANNER_LOOKAHEAD, StepExpression


def schedule(p):
    return make_arrivals({"process": "schedule", "p": p})


def test_a_per_step_list_is_its_own_table_and_draws_against_it():
    table = [0.9, 0.1, 0.5, 1.0, 0.0, 0.7]
    process = schedule(table)
    assert process.kind == "steps"
    assert process.probabilities(6).tolist() == table
    bits = process.draw(6, np.random.default_rng(4))
    u = np.random.default_rng(4).random(6)
    assert bits.tolist() == [int(u[t] < table[t]) for t in range(6)]


def test_pieces_match_a_plain_table():
    process = schedule([[1, 0.8], [4, 0.2], [7, 0.5]])
    plain = [0.8 if t < 4 else 0.2 if t < 7 else 0.5 for t in range(1, 21)]
    assert process.probabilities(20).tolist() == plain
    assert process.probabilities(2).tolist() == [0.8, 0.8]


def test_an_expression_matches_the_same_function_in_python():
    text = "0.2 if 10 <= t < 15 else min(0.9, 0.5 + t / 100)"

    def plain(t):
        return 0.2 if 10 <= t < 15 else min(0.9, 0.5 + t / 100)

    process = schedule(text)
    assert process.probabilities(60).tolist() == pytest.approx([plain(t) for t in range(1, 61)])
    periodic = schedule("0.9 if t % 10 < 8 and not t == 3 else abs(-0.1)")
    want = [0.9 if t % 10 < 8 and t != 3 else 0.1 for t in range(1, 31)]
    assert periodic.probabilities(30).tolist() == pytest.approx(want)


def test_a_constant_schedule_draws_the_bernoulli_bits():
    for p in ([0.6] * 40, [[1, 0.6]], "0.6"):
        bits = schedule(p).draw(40, np.random.default_rng(2))
        assert (bits == BernoulliArrivals(0.6).draw(40, np.random.default_rng(2))).all()


def test_seeds_repeat_and_text_round_trips():
    process = schedule([[1, 0.8], [10, 0.3]])
    a = process.draw(30, np.random.default_rng(1))
    assert (a == process.draw(30, np.random.default_rng(1))).all()
    for p in ([0.5, 0.25], [[1, 0.8], [10, 0.3]], "t / 100"):
        text = arrivals_text({"process": "schedule", "p": p})
        assert json.loads(text) == {"process": "schedule", "p": p}
        assert make_arrivals(text) == schedule(p)


def test_the_planners_table():
    assert schedule([0.5, 0.25]).planner_probabilities(30).tolist() == [0.5, 0.25]
    assert schedule([[1, 0.8], [4, 0.2]]).planner_probabilities(30).tolist() == [0.8] * 3 + [0.2]
    long = schedule("0.5").planner_probabilities(30)
    assert len(long) == 30 + PLANNER_LOOKAHEAD


@pytest.mark.parametrize(
    ("p", "says"),
    [
        ([0.5, 1.5], "arrivals.p: at step 2 got 1.5; allowed: a probability from 0 to 1"),
        (
            [[2, 0.5]],
            "arrivals.p: piece 1 is [2, 0.5]; allowed: [from_step, p] pieces, the first from",
        ),
        ([[1, 0.5], [1, 0.2]], "piece 2 is [1, 0.2]"),
        ([[1, 0.5], [3.5, 0.2]], "piece 2 is [3.5, 0.2]"),
        ([], "arrivals.p: got []; allowed: a list of one probability a step"),
        ("t / 10", "arrivals.p: at step 11 the expression 't / 10' gives 1.1"),
        ("1 / (t - 3)", "arrivals.p: '1 / (t - 3)' at t = 3: float division by zero"),
        ("__import__('os')", "__import__('os')\" is not allowed"),
        ("t.real", "'t.real' is not allowed"),
        ("x + 1", "'x' is not allowed"),
        ("'a'", "is not allowed"),
        ("lambda: 1", "is not allowed"),
        ("pow(t, 2)", "'pow(t, 2)' is not allowed"),
        ("0.5 +", "not an expression"),
        ("10 ** 10 ** 10", "at t = 1"),
    ],
)
def test_bad_schedules_are_one_line(p, says):
    with pytest.raises(ValueError) as caught:
        schedule(p).check_horizon(30)
    assert says in str(caught.value) and "\n" not in str(caught.value)


def test_a_per_step_list_shorter_than_the_horizon_is_refused():
    with pytest.raises(ValueError, match="lists 3 steps but the horizon is 5"):
        schedule([0.5] * 3).draw(5, np.random.default_rng(0))


def test_expressions_are_checked_at_parse_time():
    with pytest.raises(ValueError, match="not allowed"):
        StepExpression("open('x')")
    assert StepExpression("max(t, 2) ** 2")(1) == 4.0
    assert ScheduleArrivals("0.5").kind == "expression"
