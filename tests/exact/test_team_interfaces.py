"""A team's exact solve through its interfaces: `taskstream optimal --humans/--robots`,
`exact_values`, the `optimal` allocator playing a team, and `evaluate_policy`."""

from __future__ import annotations

import json

import numpy as np
import pytest

from taskstream import ConveyorConfig, ConveyorModel, make_allocator
from taskstream.exact import exact_values
from taskstream.exact.team import evaluate_policy, pack_joint, solve_team, unpack_joint
from tests.test_cli import run_main

TINY = {"n": 2, "horizon": 4, "humans": 2, "robots": 1}


def test_optimal_cli_solves_a_team(capsys):
    argv = ["optimal", "--n", "2", "--horizon", "4", "--humans", "2", "--robots", "1"]
    code, out, _ = run_main([*argv, "--json"], capsys)
    assert code == 0
    values = json.loads(out)
    config = ConveyorConfig(**TINY)
    solution = solve_team(config, tuple(int(c) for c in values["sequence"]))
    assert values["clairvoyant"]["total_reward"] == solution.values["fixed"]["clairvoyant"][0]
    assert values["v_star"]["total_reward"] == solution.values["bernoulli"]["optimal"][0]
    assert values["optimum_kind"] == "clairvoyant"
    for name, pair in values["allocators"].items():  # on the sequence: below the bound
        assert pair["total_reward"] <= values["clairvoyant"]["total_reward"] + 1e-9, name
    code, table, _ = run_main(argv, capsys)
    assert code == 0 and "2 humans and 1 robot" in table

    code, out, _ = run_main([*argv, "--bound-only", "--json"], capsys)
    assert code == 0
    bound = json.loads(out)
    assert bound["bound"]["total_reward"] == values["clairvoyant"]["total_reward"]
    assert bound["allocators"] is None


def test_a_teams_bound_refuses_relaxation_and_checkpoint(capsys):
    argv = ["optimal", "--n", "2", "--horizon", "4", "--humans", "2", "--relax", "tireless"]
    code, _, err = run_main(argv, capsys)
    assert code == 2
    assert err.strip().count("\n") == 0 and "relax" in err


def test_exact_values_of_a_team_under_bernoulli_arrivals():
    config = ConveyorConfig(**TINY)
    values = exact_values(config, "bernoulli")
    assert values["optimum_kind"] == "v_star"
    best = values["v_star"]["total_reward"]
    assert values["allocators"]["optimal"]["total_reward"] == best
    for name in ("random", "greedy", "heuristic"):
        assert values["allocators"][name]["total_reward"] < best


def test_the_optimal_allocator_plays_a_team_and_its_policy_evaluates_to_v_star():
    config = ConveyorConfig(**TINY)
    model = ConveyorModel(config)
    allocator = make_allocator("optimal", model, seed=0)
    v_star = solve_team(config).values["bernoulli"]["optimal"]
    assert evaluate_policy(config, allocator.act) == pytest.approx(v_star, rel=1e-12)
    state = model.initial_state()
    actions = allocator.act(state)
    assert len(actions) == 3
    rng = np.random.default_rng(0)
    for _ in range(config.horizon):  # a trial: every state it meets has an entry
        state, _, _ = model.team_step(state, allocator.act(state), rng)


def test_a_deterministic_allocators_exact_value_matches_its_trials():
    config = ConveyorConfig(n=3, horizon=6, humans=1, robots=2)
    model = ConveyorModel(config)
    fifo = make_allocator("fifo", model, seed=0)
    exact, _ = evaluate_policy(config, fifo.act)
    rng = np.random.default_rng(7)
    totals = []
    for _ in range(3000):
        state, total = model.initial_state(), 0.0
        for _ in range(config.horizon):
            state, reward, _ = model.team_step(state, fifo.act(state), rng)
            total += reward
        totals.append(total)
    half_width = 4 * np.std(totals) / np.sqrt(len(totals))  # four standard errors
    assert abs(np.mean(totals) - exact) < half_width


def test_joint_action_indices_round_trip():
    config = ConveyorConfig(n=3, humans=2, robots=2)
    for actions in [(0, 1, 2, 3), (6, 5, 4, 0), (6, 6, 6, 6)]:
        assert unpack_joint(pack_joint(actions, config), config) == actions


def test_a_teams_memory_limit_is_the_callers():
    """`exact_values` and the bound hand their max_bytes to the team's solve, which refuses
    in one line once its stages would hold more."""
    config = ConveyorConfig(n=3, humans=2, robots=1, horizon=12)
    with pytest.raises(ValueError, match=r"^n: got 3 with 2 humans and 1 robot .*max_bytes\)$"):
        exact_values(config, "paper", max_bytes=10_000)
    from taskstream.exact.clairvoyant import bound_values

    with pytest.raises(ValueError, match=r"allowed: at most 0\.00 GB \(max_bytes\)$"):
        bound_values(config, "paper", max_bytes=1_000)


def test_a_bad_sequence_or_policy_answer_is_refused_in_one_line():
    config = ConveyorConfig(**TINY)
    for sequence in ((1, 0), (1, 0, 2, 1), ("1", 0, 1, 1)):
        with pytest.raises(ValueError, match=r"^sequence: got .*; allowed: at least 4 bits"):
            solve_team(config, sequence)
        with pytest.raises(ValueError, match=r"^sequence: got "):
            evaluate_policy(config, lambda state: (0, 0, 0), sequence)
    width = config.n + 4
    for answer in ((0, 0), (0, 0, width), (0, 0, -1), "abc", (0.0, 0, 0)):
        with pytest.raises(ValueError, match=r"^policy: returned .*; allowed: 3 action indices"):
            evaluate_policy(config, lambda state, a=answer: a)
