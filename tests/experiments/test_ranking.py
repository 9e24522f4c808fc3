"""The ranking across scenarios (ranking.py) on hand-made results: ranks with ties, an
allocator missing from a scenario, swaps and ties against the baseline, their paired and
Welch intervals against scipy; and the report's section built from it."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy import stats

from taskstream.experiments import compare_rankings, welch_interval
from taskstream.experiments.ranking import SAME, SWAP, TIE
from taskstream.experiments.report import write_report


def _trials(*values: float) -> dict[int, float]:
    return dict(enumerate(values))


# Baseline: Best > A > B = C (B and C tied), Extra run here only.
# Swapped: A and B swap clearly, B and C are ordered (tie -> order), Extra missing.
# Noisy: A and B swap within noise; C is not run.
VALUES = {
    "baseline": {
        "Best": _trials(9, 10, 11, 10),
        "A": _trials(5, 6, 7, 6),
        "B": _trials(1, 3, 2, 2),
        "C": _trials(3, 1, 2, 2),
        "Extra": _trials(20, 20, 21, 19),
    },
    "swapped": {
        "Best": _trials(9, 10, 11, 10),
        "A": _trials(1, 2, 1, 0),
        "B": _trials(6, 5, 6, 7),
        "C": _trials(0, -1, 0, 1),
    },
    "noisy": {
        "Best": _trials(9, 10, 11, 10),
        "A": _trials(4, 8, 3, 7),
        "B": _trials(8, 3, 9, 4.5),
    },
}


def _pair(comparison, scenario, above, below):
    (pair,) = [
        p
        for p in comparison.pairs
        if p.scenario == scenario and {p.above, p.below} == {above, below}
    ]
    return pair


def test_ranks_share_ties_and_ignore_an_allocator_run_in_some_scenarios_only():
    c = compare_rankings(VALUES)
    assert c.baseline == "baseline" and c.scenarios == ("baseline", "swapped", "noisy")
    assert c.common == ("Best", "A", "B")  # C is not run in "noisy", Extra only in baseline
    # Extra leads the baseline, but ranks are among the common allocators: Best is still 1,
    # and Extra takes the place it would among them.
    assert c.rank("Best", "baseline") == 1 and c.rank("Extra", "baseline") == 1
    assert (c.rank("A", "baseline"), c.rank("B", "baseline"), c.rank("C", "baseline")) == (2, 3, 3)
    assert [c.rank(a, "swapped") for a in ("Best", "A", "B", "C")] == [1, 3, 2, 4]
    assert c.rank("Extra", "swapped") is None and c.rank("C", "noisy") is None
    assert c.allocators[:2] in (("Best", "Extra"), ("Extra", "Best"))
    assert c.means["A", "noisy"].mean == pytest.approx(5.5)


def test_pairs_against_the_baseline_swap_tie_or_keep_their_order():
    c = compare_rankings(VALUES)
    swap = _pair(c, "swapped", "A", "B")
    assert (swap.above, swap.below, swap.kind) == ("A", "B", SWAP)
    assert swap.baseline.difference.mean == pytest.approx(4.0)
    assert swap.here.difference.mean == pytest.approx(-5.0)
    assert swap.clear  # both paired intervals exclude 0
    noisy = _pair(c, "noisy", "A", "B")
    assert noisy.kind == SWAP and not noisy.clear
    assert noisy.here.difference.mean == pytest.approx(5.5 - 6.125)
    tie = _pair(c, "swapped", "B", "C")
    assert tie.kind == TIE and tie.baseline.difference.mean == 0  # tied in the baseline only
    assert _pair(c, "swapped", "Best", "A").kind == SAME
    # Pairs need both allocators in both scenarios: nothing with Extra, nothing with C in noisy.
    assert not [p for p in c.pairs if "Extra" in (p.above, p.below)]
    assert not [p for p in c.pairs if p.scenario == "noisy" and "C" in (p.above, p.below)]
    assert {p.kind for p in c.changes()} == {SWAP, TIE}
    swapped = c.agreement("swapped")
    assert (swapped.pairs, swapped.same, swapped.swapped, swapped.tied) == (6, 4, 1, 1)
    base = [c.means[a, "baseline"].mean for a in ("Best", "A", "B", "C")]
    here = [c.means[a, "swapped"].mean for a in ("Best", "A", "B", "C")]
    assert swapped.kendall_tau == pytest.approx(stats.kendalltau(base, here).statistic)


def test_intervals_are_the_paired_t_and_welchs():
    c = compare_rankings(VALUES)
    pair = _pair(c, "noisy", "A", "B")
    here = np.array([4, 8, 3, 7]) - np.array([8, 3, 9, 4.5])
    base = np.array([5, 6, 7, 6]) - np.array([1, 3, 2, 2])
    low, high = stats.t.interval(0.95, 3, loc=here.mean(), scale=stats.sem(here))
    assert (pair.here.difference.low, pair.here.difference.high) == pytest.approx((low, high))
    assert pair.here.p_value == pytest.approx(stats.ttest_rel(here, np.zeros(4)).pvalue)
    welch = stats.ttest_ind(here, base, equal_var=False).confidence_interval(0.95)
    assert (pair.change.low, pair.change.high) == pytest.approx((welch.low, welch.high))


def test_welch_interval_against_scipy_and_at_its_edges():
    rng = np.random.default_rng(3)
    a, b = rng.normal(1, 2, 12), rng.normal(0, 1, 7)
    ours = welch_interval(a, b)
    theirs = stats.ttest_ind(a, b, equal_var=False).confidence_interval(0.95)
    assert (ours.low, ours.high) == pytest.approx((theirs.low, theirs.high), rel=1e-10)
    assert welch_interval([1.0, 1.0], [0.0, 0.0]).half_width == 0
    assert math.isnan(welch_interval([1.0], [0.0, 2.0]).half_width)
    assert welch_interval([], [1.0]).n == 0


def test_the_baseline_is_named_or_first_and_nothing_to_compare_is_none():
    assert compare_rankings(VALUES, baseline="noisy").scenarios == ("noisy", "baseline", "swapped")
    first = {"x": VALUES["swapped"], "y": VALUES["noisy"]}
    assert compare_rankings(first).baseline == "x"
    with pytest.raises(ValueError, match=r"baseline: got 'z'; allowed: a scenario .*\(x, y\)"):
        compare_rankings(first, baseline="z")
    assert compare_rankings({"only": VALUES["swapped"]}) is None
    apart = {"x": {"A": _trials(1, 2)}, "y": {"B": _trials(1, 2), "C": _trials(2, 3)}}
    assert compare_rankings(apart) is None  # no pair runs in both


def _rows(values) -> list[dict]:
    """Store-like rows of hand-made total rewards (other metrics 0)."""
    config = json.dumps({"n": 3})
    metrics = ("packed", "missed", "collisions", "human_failures", "human_rests", "robot_rests")
    return [
        {
            "experiment": "hand",
            "scenario": scenario,
            "allocator": allocator,
            "trial": trial,
            "paper": None,
            "published": None,
            "n": 3,
            "scenario_config": config,
            "arrivals": "bernoulli",
            "allocator_name": "heuristic",
            "allocator_options": "{}",
            "total_reward": float(value),
            "decision_seconds": 0.0,
            "wall_seconds": 0.0,
            "version": "test",
            **{m: 0 for m in metrics},
        }
        for scenario, cells in values.items()
        for allocator, trials in cells.items()
        for trial, value in trials.items()
    ]


def test_the_report_section_ranks_lists_changes_and_draws_the_figure(tmp_path):
    files = write_report(_rows(VALUES), tmp_path, viewers=False)
    md = files.markdown.read_text()
    section = md.split("## How the ranking changes across scenarios")[1].split("\n## ")[0]
    assert "| allocator | baseline (baseline) | noisy | swapped |" in section
    assert "| Extra | (1): 20.0 | — | — |" in section
    assert "| C | (3): 2.0 | — | (4): 0.0 |" in section
    assert "| swapped | 6 | 4 | 1 | 1 | 1 |" in section  # pairs, same, swapped, clear, tied
    assert "| swapped | A | B | 4 / 4 | +4.00 ± " in section
    assert "swap, both intervals exclude 0" in section and "swap within noise" in section
    assert "| swapped | B | C | 4 / 4 | +0.00 ± " in section and "tied in the baseline" in section
    assert (tmp_path / "ranking.png").read_bytes()[:4] == b"\x89PNG"
    assert "ranking.png" in md and "ranking.png" in files.html.read_text()
    other = write_report(_rows(VALUES), tmp_path / "b", viewers=False, baseline="swapped")
    assert "| allocator | swapped (baseline) |" in other.markdown.read_text()


def test_one_scenario_has_no_ranking_section(tmp_path):
    md = write_report(_rows({"s": VALUES["swapped"]}), tmp_path, viewers=False).markdown
    assert "How the ranking changes" not in md.read_text()
    assert not (tmp_path / "ranking.png").exists()


def test_with_fewer_than_two_common_allocators_each_scenario_ranks_its_own():
    values = {
        "x": {"A": _trials(1, 2), "B": _trials(5, 6), "C": _trials(3, 3)},
        "y": {"A": _trials(4, 4), "D": _trials(1, 2)},
        "z": {"A": _trials(0, 1), "C": _trials(1, 2)},
    }
    c = compare_rankings(values)
    assert c.common == ("A",) and not c.among_common
    assert [c.rank(a, "x") for a in ("B", "C", "A")] == [1, 2, 3]
    assert [c.rank(a, "y") for a in ("A", "D")] == [1, 2]
    assert [(p.scenario, p.above, p.below, p.kind) for p in c.pairs] == [("z", "C", "A", SAME)]
