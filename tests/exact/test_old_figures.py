"""The solver's figures stay those of the solver it replaced (commit cba451d, before
robot grouping and the bilinear values): every value and packed column at n = 3,
horizon 30, on each preset's default sequence, to 1e-9."""

import pytest

from taskstream.allocators.rules import RULE_PRESETS
from taskstream.conveyor import ConveyorConfig
from taskstream.exact import default_sequence, solve

TOL = 1e-9

# Printed by the old solver: solve(config, default_sequence(config), greedy=..., heuristic=...).
OLD = {
    "spec": {
        "bernoulli": {
            "optimal": (53.994582926846306, 10.407847929508085),
            "random": (-27.9320144854972, 0.4277152111891246),
            "greedy": (32.71885386954608, 7.932251287364314),
            "heuristic": (39.908431101316665, 9.217517921306124),
        },
        "fixed": {
            "clairvoyant": (57.545900017947076, 10.648266518395046),
            "optimal": (57.36806302634106, 10.61734090583482),
            "random": (-27.783306222903548, 0.45255768455139217),
            "greedy": (37.82640930282729, 8.404867383805145),
            "heuristic": (43.55570108178573, 9.481942597425354),
        },
    },
    "boxpusher": {
        "bernoulli": {
            "optimal": (56.37458179543029, 10.941022588421054),
            "random": (-28.34059554247515, 0.34369103045604366),
            "greedy": (37.036859959888744, 8.720599732513207),
            "heuristic": (37.483857197003644, 9.270444722373927),
        },
        "fixed": {
            "clairvoyant": (60.060981725699946, 11.186556431012228),
            "optimal": (59.87535197291143, 11.162137153764174),
            "random": (-28.2131232635462, 0.36509738488292004),
            "greedy": (41.25252581545267, 9.093640992444405),
            "heuristic": (40.73357456953424, 9.511521893229867),
        },
    },
}
OLD_REACHABLE = {"spec": 446221, "boxpusher": 242845}


def _config(preset):
    return ConveyorConfig(n=3) if preset == "spec" else ConveyorConfig.preset(preset, n=3)


@pytest.fixture(scope="module", params=["spec", "boxpusher"])
def solved(request):
    preset = request.param
    config = _config(preset)
    rules = RULE_PRESETS[preset]
    sequence = default_sequence(config)
    return preset, solve(config, sequence, greedy=rules["greedy"], heuristic=rules["heuristic"])


def test_values_equal_the_old_solvers(solved):
    preset, solution = solved
    assert solution.reachable_states == OLD_REACHABLE[preset]
    assert solution.values.keys() == OLD[preset].keys()
    for mode, names in OLD[preset].items():
        assert solution.values[mode].keys() == names.keys()
        for name, (value, packed) in names.items():
            got_value, got_packed = solution.values[mode][name]
            assert got_value == pytest.approx(value, abs=TOL), (mode, name)
            assert got_packed == pytest.approx(packed, abs=TOL), (mode, name)


@pytest.mark.parametrize("preset", ["spec", "boxpusher"])
def test_v_star_only_and_parallel_give_the_same_v_star(preset):
    config = _config(preset)
    sequence = default_sequence(config)
    full = solve(config, sequence)
    alone = solve(config, sequence, v_star_only=True)
    threaded = solve(config, sequence, parallel=True)
    assert alone.values == {"bernoulli": {"optimal": full.values["bernoulli"]["optimal"]}}
    assert alone.clairvoyant_policy is None
    assert threaded.values == full.values
    for t in range(config.horizon):
        assert (alone.policy[t] == full.policy[t]).all()
        assert (threaded.policy[t] == full.policy[t]).all()
        assert (threaded.clairvoyant_policy[t] == full.clairvoyant_policy[t]).all()
