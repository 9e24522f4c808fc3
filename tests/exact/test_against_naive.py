"""The compiled dynamic programming equals a plain expectimax on tiny instances."""

import pytest

from taskstream.conveyor import ConveyorConfig, ConveyorModel
from taskstream.exact import solve

from .naive import expectimax

CASES = [
    (ConveyorConfig(n=1, horizon=4), (1, 1, 0, 1)),
    (ConveyorConfig(n=2, horizon=3), (1, 0, 1)),
    (ConveyorConfig(n=2, horizon=4, lr_bias=1, p_arrival=0.6), (1, 1, 1, 0)),
]
TOL = 1e-9


@pytest.fixture(scope="module", params=range(len(CASES)), ids=lambda i: f"case{i}")
def case(request):
    config, sequence = CASES[request.param]
    return ConveyorModel(config), sequence, solve(config, sequence)


def test_optimum_equals_expectimax(case):
    model, sequence, solution = case
    v_star, _ = expectimax(model, "optimal")
    clair, _ = expectimax(model, "optimal", arrivals=sequence)
    assert solution.values["bernoulli"]["optimal"][0] == pytest.approx(v_star, abs=TOL)
    assert solution.values["fixed"]["clairvoyant"][0] == pytest.approx(clair, abs=TOL)


@pytest.mark.parametrize("kind", ["random", "greedy", "heuristic"])
def test_allocator_values_equal_expectimax(case, kind):
    model, sequence, solution = case
    for mode, arrivals in (("bernoulli", None), ("fixed", sequence)):
        value, packed = expectimax(model, kind, arrivals=arrivals)
        got_value, got_packed = solution.values[mode][kind]
        assert got_value == pytest.approx(value, abs=TOL), mode
        assert got_packed == pytest.approx(packed, abs=TOL), mode


def test_optimal_policy_values_equal_expectimax_of_its_table(case):
    """The V* policy, read back by state, scores V* under Bernoulli arrivals, and on the
    fixed sequence what the backward pass says it does."""
    model, sequence, solution = case
    table = solution.joint_action
    value, packed = expectimax(model, "table", table=table)
    assert value == pytest.approx(solution.values["bernoulli"]["optimal"][0], abs=TOL)
    assert packed == pytest.approx(solution.values["bernoulli"]["optimal"][1], abs=TOL)
    value, packed = expectimax(model, "table", arrivals=sequence, table=table)
    assert value == pytest.approx(solution.values["fixed"]["optimal"][0], abs=TOL)
    assert packed == pytest.approx(solution.values["fixed"]["optimal"][1], abs=TOL)
    clairvoyant = lambda s: solution.joint_action(s, clairvoyant=True)  # noqa: E731
    value, _ = expectimax(model, "table", arrivals=sequence, table=clairvoyant)
    assert value == pytest.approx(solution.values["fixed"]["clairvoyant"][0], abs=TOL)
