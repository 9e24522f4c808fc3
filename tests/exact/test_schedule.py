"""Dynamic programming under a planner schedule (p varying with the step) equals a plain
expectimax that mixes the two fixed arrivals by each step's p; a constant schedule gives
exactly the Bernoulli figures."""

import pytest

from taskstream.conveyor import ConveyorConfig, ConveyorModel
from taskstream.exact import exact_values, solve

from .naive import expectimax

SCHEDULE_CASES = [
    (ConveyorConfig(n=1, horizon=5), [0.9, 0.1, 1.0, 0.0, 0.5]),
    (ConveyorConfig(n=2, horizon=4), [0.2, 0.9, 0.6, 0.3]),
    (ConveyorConfig(n=2, horizon=4, lr_bias=1), [1.0, 0.0, 0.7, 0.4]),
]
TOL = 1e-9


def _schedule(p):
    return {"process": "schedule", "p": p}


@pytest.fixture(scope="module", params=range(len(SCHEDULE_CASES)), ids=lambda i: f"case{i}")
def case(request):
    base, p = SCHEDULE_CASES[request.param]
    config = ConveyorConfig(**{**base.to_dict(), "planner_arrivals": _schedule(p)})
    return ConveyorModel(base), p, solve(config)


@pytest.mark.parametrize("kind", ["optimal", "random", "greedy", "heuristic"])
def test_values_under_a_schedule_equal_expectimax(case, kind):
    model, p, solution = case
    value, packed = expectimax(model, kind, p_of_step=p)
    got_value, got_packed = solution.values["bernoulli"][kind]
    assert got_value == pytest.approx(value, abs=TOL)
    if kind != "optimal":
        assert got_packed == pytest.approx(packed, abs=TOL)


def test_the_schedule_policy_scores_its_value(case):
    model, p, solution = case
    value, packed = expectimax(model, "table", table=solution.joint_action, p_of_step=p)
    assert value == pytest.approx(solution.values["bernoulli"]["optimal"][0], abs=TOL)
    assert packed == pytest.approx(solution.values["bernoulli"]["optimal"][1], abs=TOL)


def test_a_schedule_differs_from_bernoulli_at_its_first_entry():
    """The backward pass reads each step's p, not the table's first entry alone."""
    base, p = SCHEDULE_CASES[0]
    config = ConveyorConfig(**{**base.to_dict(), "planner_arrivals": _schedule(p)})
    first = ConveyorConfig(**{**base.to_dict(), "p_arrival": p[0]})
    assert (
        solve(config).values["bernoulli"]["optimal"] != solve(first).values["bernoulli"]["optimal"]
    )


def test_a_constant_schedule_gives_exactly_the_bernoulli_figures():
    config = ConveyorConfig(n=2, horizon=6, p_arrival=0.7)
    flat = ConveyorConfig(n=2, horizon=6, planner_arrivals=_schedule([0.7] * 6))
    seq = (1, 0, 1, 1, 0, 1)
    assert solve(flat, seq).values == solve(config, seq).values
    bern = exact_values(config, "bernoulli")
    sched = exact_values(config, _schedule([0.7] * 6))
    for key in ("v_star", "optimum", "allocators", "clairvoyant"):
        assert sched[key] == bern[key], key
    assert sched["optimum_kind"] == "v_star"


def test_exact_values_under_schedule_arrivals_is_the_schedule_optimum():
    base, p = SCHEDULE_CASES[1]
    values = exact_values(base, _schedule(p))
    value, _ = expectimax(ConveyorModel(base), "optimal", p_of_step=p)
    assert values["v_star"]["total_reward"] == pytest.approx(value, abs=TOL)
    assert values["config"]["planner_arrivals"] == _schedule(p)


def test_a_schedule_shorter_than_the_horizon_is_refused_for_the_solve():
    with pytest.raises(ValueError, match="^arrivals.p: the schedule lists 2 steps"):
        exact_values(ConveyorConfig(n=2, horizon=4), _schedule([0.5, 0.5]))
