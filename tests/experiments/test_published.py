"""The authors' published trials: loaded from the package data, tested against ours
(Welch and Mann-Whitney, as scipy computes them), and reported beside ours."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest
from scipy import stats

from taskstream.experiments import (
    ResultStore,
    mean_interval,
    parse,
    published_trials,
    run_experiment,
    two_sample_test,
)
from taskstream.experiments.report import exact_of, write_report

#: The published figures: (key, n) -> total reward mean, its 95% half-width, packed after
#: 29 steps and after 30 steps, and the human's rest actions.
PUBLISHED = {
    ("random", 5): (-28.26, 1.08, 0.30, 0.30, 3.38),
    ("greedy", 5): (34.77, 2.68, 8.28, 8.68, 0.00),
    ("mcts_random_rollouts", 5): (44.84, 2.58, 9.22, 9.70, None),
    ("mcts_heuristic", 5): (52.75, 1.64, 10.26, 10.56, 6.68),
    ("mcts_heuristic", 9): (50.60, 1.85, 10.08, 10.42, None),
    ("mcts_heuristic", 13): (46.53, 3.03, 9.46, 9.94, None),
}


def test_the_published_trials_load_from_the_package_data():
    trials = published_trials()
    assert set(trials) == set(PUBLISHED)
    assert sum(t.trials for t in trials.values()) == 300
    for key, (mean, half, packed29, packed30, rests) in PUBLISHED.items():
        t = trials[key]
        assert t.trials == 50
        reward = mean_interval(t.values("total_reward"))
        assert round(reward.mean, 2) == mean and round(reward.half_width, 2) == half, key
        assert round(t.values("packed_before_last").mean(), 2) == packed29, key
        assert round(t.values("packed").mean(), 2) == packed30, key
        if rests is not None:
            assert round(t.values("human_rests").mean(), 2) == rests, key
    assert trials["mcts_heuristic", 9].script == "mcts_9"


def test_the_two_sample_tests_are_scipys():
    theirs = published_trials()["greedy", 5].values("total_reward")
    ours = np.random.default_rng(1).normal(31.0, 9.0, 80)
    test = two_sample_test(ours, theirs)
    welch = stats.ttest_ind(ours, theirs, equal_var=False)
    mw = stats.mannwhitneyu(ours, theirs, alternative="two-sided")
    assert test.welch_t == pytest.approx(welch.statistic, rel=1e-12)
    assert test.welch_p == pytest.approx(welch.pvalue, rel=1e-12)
    assert test.mann_whitney_u == mw.statistic
    assert test.mann_whitney_p == pytest.approx(mw.pvalue, rel=1e-12)
    assert test.rejects(0.01) == (welch.pvalue < 0.01 or mw.pvalue < 0.01)
    # Degenerate samples: equal constants do not reject, unequal ones do (by Welch).
    assert not two_sample_test([-30.0] * 3, [-30.0] * 4).rejects()
    assert two_sample_test([-30.0] * 3, [-29.0] * 4).welch_p == 0.0
    assert np.isnan(two_sample_test([1.0], [1.0, 2.0]).welch_p)


FILE = textwrap.dedent(
    """\
    [experiment]
    name = "published"
    seed = 9
    trials = 4

    [[allocator]]
    label = "Random"
    name = "random"
    preset = "boxpusher"
    published = "random"

    [[allocator]]
    label = "Greedy"
    name = "greedy"
    preset = "boxpusher"
    published = "greedy"

    [[allocator]]
    label = "MCTS, heuristic rollouts"
    name = "mcts"
    preset = "boxpusher"
    published = "mcts_heuristic"
    trials = 3
    options = { rollout = "heuristic", iterations = 40 }

    [[scenario]]
    name = "n5"
    preset = "boxpusher"
    arrivals = "boxpusher"
    n = 5
    """
)


@pytest.fixture(scope="module")
def rows(tmp_path_factory):
    db = tmp_path_factory.mktemp("published") / "r.sqlite"
    run_experiment(parse(FILE), db, jobs=1, progress=False)
    with ResultStore(db) as store:
        return store.rows()


def _table_row(md: str, first: str) -> list[str]:
    line = next(x for x in md.splitlines() if x.startswith(f"| {first} |"))
    return [c.strip() for c in line.strip("|").split("|")]


def test_the_report_puts_the_published_trials_and_the_tests_beside_ours(rows, tmp_path):
    md = write_report(rows, tmp_path / "report").markdown.read_text()
    assert "The authors' published trials, ours beside them" in md
    assert "Table I" not in md  # no allocator names a row of the paper's tables
    for heading in (
        "total reward (published)",
        "Welch p",
        "Mann-Whitney p",
        "at 0.01",
        "packed after 29 steps (ours)",
        "packed after 29 steps (published)",
        "packed after 30 steps (published)",
        "human rests (published)",
    ):
        assert heading in md, heading
    for figure in ("-28.26 ± 1.08", "34.77 ± 2.68", "52.75 ± 1.64", "8.28 ± ", "6.68 ± "):
        assert figure in md, figure
    greedy = _table_row(md, "Greedy")
    ours = np.array([r["total_reward"] for r in rows if r["allocator"] == "Greedy"])
    theirs = published_trials()["greedy", 5].values("total_reward")
    assert greedy[3] == "greedy (greedy_actions)" and greedy[4] == "4 / 50"
    assert greedy[5] == mean_interval(ours).format(2)
    p = stats.ttest_ind(ours, theirs, equal_var=False).pvalue
    assert greedy[8] == ("< 0.001" if p < 0.001 else f"{p:.3f}")
    assert greedy[10] in ("rejects", "does not reject")
    # The MCTS here plans with 40 pulls, not the authors' 5,000: said so.
    assert "iterations 40 (theirs 5000)" in md


def test_exact_values_stand_beside_the_published_intervals(rows, tmp_path):
    allocators = {
        "optimal": {"total_reward": 59.4, "packed": 11.1},
        "random": {"total_reward": -28.9, "packed": 0.23},
        "greedy": {"total_reward": 30.0, "packed": 8.6},
        "heuristic": {"total_reward": 38.2, "packed": 9.6},
    }
    exact = {
        "allocators": allocators,
        "by_rules": {"boxpusher": allocators},
        "rules": "boxpusher",
        "arrivals": "boxpusher",
        "v_star": None,
        "clairvoyant": {"total_reward": 59.6, "packed": 11.15},
        "optimum": {"total_reward": 59.6, "packed": 11.15},
        "optimum_kind": "clairvoyant",
    }
    md = write_report(rows, tmp_path / "report", exact={"n5": exact}).markdown.read_text()
    assert "Exact expectations beside the published trials" in md
    random = _table_row(md, "random")
    assert random[1] == "-28.90" and random[4] == "-28.26 ± 1.08" and random[5] == "yes"
    greedy = _table_row(md, "greedy")
    assert greedy[1] == "30.00" and greedy[5] == "no"  # below 34.77 - 2.68
    assert _table_row(md, "heuristic")[3:] == ["—", "—", "—"]
    assert "every published mean at n = 5 is below it" in md
    # The optimality-gap table matches allocators to the variant they were built as.
    greedy_row = next(r for r in rows if r["allocator"] == "Greedy")
    assert exact_of(exact, greedy_row) == allocators["greedy"]
    spec_greedy = {**greedy_row, "allocator_options": "{}"}
    assert exact_of(exact, spec_greedy) is None
    assert exact_of(exact, {**greedy_row, "allocator_name": "mcts"}) is None
