"""What exact values must satisfy: bounds between them, agreement with sampled trials,
the allocator, the size limit, and the grouping of human outcomes the fast path uses."""

import json

import numpy as np
import pytest

from taskstream import make_allocator, run_episode
from taskstream.cli import main
from taskstream.conveyor import ConveyorConfig, ConveyorModel, kernel
from taskstream.conveyor.layout import STATE_SIZE
from taskstream.exact import exact_values, solve
from taskstream.exact._dp import _human_effects, _human_table, robot_table
from taskstream.exact.space import decode_index

CONFIG = ConveyorConfig(n=3, horizon=8)
SEQUENCE = (1, 1, 1, 0, 1, 1, 1, 1)


@pytest.fixture(scope="module")
def solution():
    return solve(CONFIG, SEQUENCE)


def test_v_star_is_at_least_every_allocator(solution):
    values = solution.values["bernoulli"]
    for name in ("random", "greedy", "heuristic"):
        assert values["optimal"][0] >= values[name][0] - 1e-9, name


def test_clairvoyant_bound_is_at_least_every_online_value(solution):
    values = solution.values["fixed"]
    for name in ("optimal", "random", "greedy", "heuristic"):
        assert values["clairvoyant"][0] >= values[name][0] - 1e-9, name
    assert values["clairvoyant"][0] > values["heuristic"][0]


def _interval(samples, z=4.0):
    mean = float(np.mean(samples))
    half = z * float(np.std(samples, ddof=1)) / np.sqrt(len(samples))
    return mean - half, mean + half


@pytest.mark.parametrize("arrivals", ["fixed", "bernoulli"])
def test_heuristic_exact_value_inside_monte_carlo_interval(solution, arrivals):
    """4000 seeded trials; the interval is the mean +- 4 standard errors."""
    model = ConveyorModel(CONFIG)
    heuristic = make_allocator("heuristic", model)
    source = "".join(map(str, SEQUENCE)) if arrivals == "fixed" else "bernoulli"
    records = [run_episode(model, heuristic, source, seed=seed) for seed in range(4000)]
    mode = "fixed" if arrivals == "fixed" else "bernoulli"
    value, packed = solution.values[mode]["heuristic"]
    low, high = _interval([r.total_reward for r in records])
    assert low <= value <= high
    low, high = _interval([r.packed for r in records])
    assert low <= packed <= high


def test_optimal_allocator_plays_the_table_and_scores_v_star():
    config = ConveyorConfig(n=2, horizon=5)
    model = ConveyorModel(config)
    allocator = make_allocator("optimal", model)
    records = [run_episode(model, allocator, "bernoulli", seed=seed) for seed in range(3000)]
    low, high = _interval([r.total_reward for r in records])
    assert low <= exact_values(config, "bernoulli")["v_star"]["total_reward"] <= high
    state = model.initial_state()
    assert allocator.act(state) == allocator.solution.joint_action(state)


def test_optimal_allocator_refuses_large_sizes_naming_the_limit():
    model = ConveyorModel(ConveyorConfig(n=9))
    with pytest.raises(ValueError, match="at most"):
        make_allocator("optimal", model)
    with pytest.raises(ValueError, match="max_bytes"):
        make_allocator("optimal", ConveyorModel(ConveyorConfig(n=2)), max_bytes=10)


def test_optimal_allocator_refuses_states_outside_its_table():
    model = ConveyorModel(ConveyorConfig(n=1, horizon=3))
    allocator = make_allocator("optimal", model)
    late = model.state_from_dict({**model.initial_state().to_dict(), "time_step": 3})
    with pytest.raises(ValueError, match="time_step"):
        allocator.act(late)


def test_grouped_human_outcomes_give_the_same_successors():
    """Pairs grouped together lead to equal successors under every robot outcome and arrival."""
    config = ConveyorConfig(n=4, horizon=12)
    p = config.params()
    n, width = config.n, config.n + 4
    solution = solve(config)
    rng = np.random.default_rng(0)
    r_dest, _, r_count = robot_table(n, p)
    failed = np.zeros((width, n + 1), np.int64)
    dest = np.zeros((width, n + 1), np.int64)
    prob = np.zeros((width, n + 1))
    counts = np.zeros(width, np.int64)
    effect_of = np.zeros((width, n + 1), np.int64)
    rep_a = np.zeros(width * (n + 1), np.int64)
    rep_c = np.zeros(width * (n + 1), np.int64)
    rows = np.zeros((width * (n + 1), STATE_SIZE), np.int64)
    s = np.zeros(STATE_SIZE, np.int64)
    a = np.zeros(STATE_SIZE, np.int64)
    b = np.zeros(STATE_SIZE, np.int64)
    space = solution.space
    for t in (3, 8, 11):
        for idx in rng.choice(solution.stages[t], 40):
            decode_index(idx, n, space.robot_locations, space.code_tsr, space.code_bits, t, s)
            _human_table(s, n, p, failed, dest, prob, counts)
            _human_effects(s, n, p, failed, dest, counts, effect_of, rep_a, rep_c, rows, a)
            for ha in range(width):
                for i in range(counts[ha]):
                    e = effect_of[ha, i]
                    ra_h, rc = rep_a[e], rep_c[e]
                    for ra in range(width):
                        for j in range(r_count[ra]):
                            for arrived in (0, 1):
                                kernel.apply_outcome(
                                    s, a, ra, ha, failed[ha, i] == 1, dest[ha, i],
                                    r_dest[ra, j], arrived, p,
                                )  # fmt: skip
                                kernel.apply_outcome(
                                    s, b, ra, ra_h, failed[ra_h, rc] == 1, dest[ra_h, rc],
                                    r_dest[ra, j], arrived, p,
                                )  # fmt: skip
                                assert np.array_equal(a, b)


def test_cli_prints_table_and_json(capsys):
    assert main(["optimal", "--n", "2", "--horizon", "4"]) == 0
    out = capsys.readouterr().out
    assert "V*" in out and "clairvoyant bound" in out and "heuristic" in out
    assert main(["optimal", "--n", "2", "--horizon", "4", "--json"]) == 0
    values = json.loads(capsys.readouterr().out)
    assert set(values["allocators"]) == {"optimal", "random", "greedy", "heuristic"}
    assert values["clairvoyant"]["total_reward"] >= values["allocators"]["optimal"]["total_reward"]
    assert main(["optimal", "--n", "9", "--arrivals", "bernoulli"]) == 2
    assert "at most" in capsys.readouterr().err
    # Over the limit on a fixed sequence: the clairvoyant bound alone.
    assert main(["optimal", "--n", "3", "--horizon", "4", "--max-memory-mb", "1"]) == 0
    assert "allocators' exact values were not computed" in capsys.readouterr().out
