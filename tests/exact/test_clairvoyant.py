"""The clairvoyant bound over the fixed sequence's reachable states (`clairvoyant_bound`)
equals `solve`'s clairvoyant column; its relaxation is an upper bound on it."""

import pytest

from taskstream.conveyor import ConveyorConfig
from taskstream.exact import solve
from taskstream.exact.clairvoyant import clairvoyant_bound


def _config(rules: str, n: int) -> ConveyorConfig:
    return ConveyorConfig(n=n) if rules == "spec" else ConveyorConfig.preset("boxpusher", n=n)


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5])
@pytest.mark.parametrize("rules,arrivals", [("spec", "paper"), ("boxpusher", "boxpusher")])
def test_equals_the_solvers_clairvoyant_column(rules, arrivals, n):
    config = _config(rules, n)
    bound = clairvoyant_bound(config, arrivals)
    reward, packed = solve(config, bound.sequence).values["fixed"]["clairvoyant"]
    assert bound.total_reward == pytest.approx(reward, abs=1e-9)
    assert bound.packed == pytest.approx(packed, abs=1e-9)
    assert bound.relax is None


def test_a_short_horizon_and_another_sequence():
    config = ConveyorConfig(n=3, horizon=8, lr_bias=1)
    bound = clairvoyant_bound(config, "10110111", parallel=True)
    reward, packed = solve(config, "10110111").values["fixed"]["clairvoyant"]
    assert bound.total_reward == pytest.approx(reward, abs=1e-9)
    assert bound.packed == pytest.approx(packed, abs=1e-9)


@pytest.mark.parametrize("rules,arrivals", [("spec", "paper"), ("boxpusher", "boxpusher")])
def test_the_relaxation_is_above_the_bound(rules, arrivals):
    config = _config(rules, 3)
    exact = clairvoyant_bound(config, arrivals)
    relaxed = clairvoyant_bound(config, arrivals, relax="tireless")
    assert relaxed.total_reward >= exact.total_reward - 1e-9
    assert relaxed.reachable_states < exact.reachable_states


@pytest.mark.parametrize(
    "kwargs,message",
    [
        ({"sequence": "bernoulli"}, "sequence: got 'bernoulli'"),
        ({"sequence": None}, "sequence: got None"),
        ({"relax": "lazy"}, "relax: got 'lazy'"),
        ({"max_bytes": 1000}, "n: got 3"),
    ],
)
def test_one_line_errors(kwargs, message):
    kwargs.setdefault("sequence", "paper")
    with pytest.raises(ValueError, match=message) as err:
        clairvoyant_bound(ConveyorConfig(n=3), **kwargs)
    assert "\n" not in str(err.value)
