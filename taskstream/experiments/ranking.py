"""How the ranking of allocators changes across scenarios.

Input is plain values: scenario -> allocator -> {trial index: metric}. Each scenario's
allocators are ranked by their mean (1 the best; equal means share a rank), and every
pair of allocators is compared with its order in a baseline scenario: the same order,
swapped, or tied in one of the two. Within a scenario the trials of all allocators are
paired (the same seed on the same trial index), so a pair's difference there is a
paired difference; two scenarios have different seeds, so the change of a difference
from the baseline is a difference of independent means (Welch).

Ranks are taken among the allocators that every scenario runs (the common ones), so
that an allocator run in only some scenarios (the exact optimum, say) does not shift
the others' ranks; such an allocator gets the place it would take among the common
ones. With fewer than two common allocators, each scenario ranks all of its own.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats as _scipy

from .stats import Interval, PairedDifference, mean_interval, paired_difference, welch_interval

#: Trial values of one experiment: scenario -> allocator -> {trial index: value}.
TrialValues = Mapping[str, Mapping[str, Mapping[int, float]]]

#: How a pair's order in a scenario compares with its order in the baseline.
SAME, SWAP, TIE = "same", "swap", "tie"


@dataclass(frozen=True)
class PairChange:
    """One pair of allocators in one scenario, against the baseline's order."""

    scenario: str
    above: str
    """The pair's first allocator: the higher mean in the baseline (when tied there,
    the one listed first)."""
    below: str
    baseline: PairedDifference
    """above - below over the baseline's paired trials."""
    here: PairedDifference
    """above - below over this scenario's paired trials."""
    change: Interval
    """here - baseline: the difference of the two mean differences (Welch interval)."""
    kind: str
    """SAME (the same order, or tied in both), SWAP (the order reversed), or TIE (tied
    in one of the two, ordered in the other)."""

    @property
    def clear(self) -> bool:
        """A swap that both paired 95% intervals confirm: above - below excludes 0 in the
        baseline (above it) and here (below it)."""
        return (
            self.kind == SWAP and self.baseline.difference.low > 0 and self.here.difference.high < 0
        )


@dataclass(frozen=True)
class Agreement:
    """How one scenario's order agrees with the baseline's."""

    scenario: str
    pairs: int
    same: int
    swapped: int
    tied: int
    kendall_tau: float
    """Kendall's tau-b between the two scenarios' means over the allocators run in both
    (1: the same order, -1: reversed; NaN with fewer than two or no spread)."""


@dataclass(frozen=True)
class RankingComparison:
    """Ranks of every allocator in every scenario, and every pair against the baseline."""

    metric: str
    baseline: str
    scenarios: tuple[str, ...]
    """The baseline first, then the others in the order given."""
    allocators: tuple[str, ...]
    """By rank in the baseline (allocators not run there last, in the order given)."""
    common: tuple[str, ...]
    """The allocators that every scenario runs: the ones ranks are taken among."""
    means: Mapping[tuple[str, str], Interval]
    """(allocator, scenario) -> mean and 95% interval, where the allocator ran."""
    ranks: Mapping[tuple[str, str], int]
    """(allocator, scenario) -> rank, where the allocator ran."""
    pairs: tuple[PairChange, ...]
    """Every pair run both in the baseline and in another scenario, per scenario."""

    @property
    def among_common(self) -> bool:
        """Whether ranks are taken among the common allocators (two or more of them), not
        among each scenario's own."""
        return len(self.common) >= 2

    def rank(self, allocator: str, scenario: str) -> int | None:
        return self.ranks.get((allocator, scenario))

    def changes(self) -> tuple[PairChange, ...]:
        """The pairs whose order differs from the baseline's (swaps and ties)."""
        return tuple(p for p in self.pairs if p.kind != SAME)

    def agreement(self, scenario: str) -> Agreement:
        members = [p for p in self.pairs if p.scenario == scenario]
        kinds = [p.kind for p in members]
        both = [
            a
            for a in self.allocators
            if (a, scenario) in self.means and (a, self.baseline) in self.means
        ]
        return Agreement(
            scenario,
            len(members),
            kinds.count(SAME),
            kinds.count(SWAP),
            kinds.count(TIE),
            _kendall(
                [self.means[a, self.baseline].mean for a in both],
                [self.means[a, scenario].mean for a in both],
            ),
        )


def compare_rankings(
    values: TrialValues, *, baseline: str | None = None, metric: str = "total_reward"
) -> RankingComparison | None:
    """Rank the allocators of each scenario by their mean `metric` and compare every pair
    with the baseline (default: the scenario named "baseline", else the first given).

    None when there is nothing to compare: fewer than two scenarios, or no pair of
    allocators that runs both in the baseline and in another scenario.
    """
    scenarios = [s for s in values if values[s]]
    if baseline is None:
        baseline = "baseline" if "baseline" in scenarios else (scenarios[0] if scenarios else None)
    elif baseline not in scenarios:
        allowed = ", ".join(scenarios) or "none"
        raise ValueError(
            f"baseline: got {baseline!r}; allowed: a scenario of the results ({allowed})"
        )
    if baseline is None or len(scenarios) < 2:
        return None
    order = [baseline] + [s for s in scenarios if s != baseline]
    listed = list(dict.fromkeys(a for s in order for a in values[s]))
    means = {(a, s): mean_interval(list(values[s][a].values())) for s in order for a in values[s]}
    common = [a for a in listed if all(a in values[s] for s in order)]
    ranks = {}
    for s in order:
        reference = common if len(common) >= 2 else list(values[s])
        for a in values[s]:
            mine = means[a, s].mean
            ranks[a, s] = 1 + sum(1 for b in reference if b != a and means[b, s].mean > mine)
    allocators = sorted(listed, key=lambda a: (ranks.get((a, baseline), math.inf), listed.index(a)))
    pairs = tuple(
        _pair(values, s, a, b, baseline)
        for s in order[1:]
        for i, a in enumerate(allocators)
        for b in allocators[i + 1 :]
        if _shared(values[s], a, b) and _shared(values[baseline], a, b)
    )
    if not pairs:
        return None
    return RankingComparison(
        metric, baseline, tuple(order), tuple(allocators), tuple(common), means, ranks, pairs
    )


def _pair(values: TrialValues, scenario: str, a: str, b: str, baseline: str) -> PairChange:
    """The pair (a, b), a listed first, oriented so that `above` leads in the baseline
    (its mean difference over the trials both have)."""
    base = _paired(values[baseline], a, b)
    if base.difference.mean < 0:
        a, b = b, a
        base = _paired(values[baseline], a, b)
    here = _paired(values[scenario], a, b)
    change = welch_interval(
        _differences(values[scenario], a, b), _differences(values[baseline], a, b)
    )
    sign_base, sign_here = np.sign(base.difference.mean), np.sign(here.difference.mean)
    if sign_base == sign_here:
        kind = SAME
    elif sign_base * sign_here < 0:
        kind = SWAP
    else:
        kind = TIE
    return PairChange(scenario, a, b, base, here, change, kind)


def _shared(cells: Mapping[str, Mapping[int, float]], a: str, b: str) -> bool:
    """Whether a and b both ran here, on at least one common trial index."""
    return a in cells and b in cells and bool(set(cells[a]) & set(cells[b]))


def _differences(cells: Mapping[str, Mapping[int, float]], a: str, b: str) -> np.ndarray:
    """a - b on every trial index both have, in trial order."""
    trials = sorted(set(cells[a]) & set(cells[b]))
    return np.array([cells[a][t] - cells[b][t] for t in trials], dtype=np.float64)


def _paired(cells: Mapping[str, Mapping[int, float]], a: str, b: str) -> PairedDifference:
    trials = sorted(set(cells[a]) & set(cells[b]))
    return paired_difference([cells[a][t] for t in trials], [cells[b][t] for t in trials])


def _kendall(x: Sequence[float], y: Sequence[float]) -> float:
    if len(x) < 2 or len(set(x)) < 2 or len(set(y)) < 2:
        return math.nan
    return float(_scipy.kendalltau(x, y).statistic)
