"""Means with Student-t intervals, paired differences with their t-tests, and two-sample
tests against published trials.

docs/scenario.md: intervals are 95% intervals of the mean over trials (Student t). Trials of
two allocators with the same index share their environment randomness (seeds.py),
so allocators are compared by the mean of their per-trial differences. Published
trials share nothing with ours, so they are compared as independent samples.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats as _scipy


@dataclass(frozen=True)
class Interval:
    """A mean over `n` values and the half-width of its confidence interval."""

    mean: float
    half_width: float
    """NaN with fewer than two values."""
    sd: float
    """Sample standard deviation (n - 1 in the denominator)."""
    n: int

    @property
    def low(self) -> float:
        return self.mean - self.half_width

    @property
    def high(self) -> float:
        return self.mean + self.half_width

    def format(self, digits: int = 2) -> str:
        if math.isnan(self.half_width):
            return f"{self.mean:.{digits}f}"
        return f"{self.mean:.{digits}f} ± {self.half_width:.{digits}f}"


@dataclass(frozen=True)
class PairedDifference:
    """Mean of a - b over paired trials, its interval, and the paired t-test."""

    difference: Interval
    t: float
    p_value: float
    """Two-sided; NaN with fewer than two pairs."""


def t_quantile(confidence: float, dof: int) -> float:
    """The two-sided Student-t critical value: P(|T| <= q) = confidence."""
    return float(_scipy.t.ppf(0.5 + confidence / 2, dof))


def mean_interval(values: Sequence[float], confidence: float = 0.95) -> Interval:
    """Mean and Student-t interval of the mean."""
    x = np.asarray(values, dtype=np.float64)
    n = x.size
    if n == 0:
        return Interval(math.nan, math.nan, math.nan, 0)
    mean = float(x.mean())
    if n < 2:
        return Interval(mean, math.nan, math.nan, 1)
    sd = float(x.std(ddof=1))
    return Interval(mean, t_quantile(confidence, n - 1) * sd / math.sqrt(n), sd, n)


def paired_difference(
    a: Sequence[float], b: Sequence[float], confidence: float = 0.95
) -> PairedDifference:
    """a - b trial by trial (equal lengths, same trial order): interval and t-test."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if a.shape != b.shape:
        raise ValueError(f"paired_difference: got {a.size} and {b.size} values; allowed: equal")
    diff = mean_interval(a - b, confidence)
    if diff.n < 2:
        return PairedDifference(diff, math.nan, math.nan)
    if diff.sd == 0:
        # Every pair differs by the same amount: no spread to test against.
        same = diff.mean == 0
        return PairedDifference(
            diff, 0.0 if same else math.copysign(math.inf, diff.mean), 1.0 if same else 0.0
        )
    t = diff.mean / (diff.sd / math.sqrt(diff.n))
    p = float(2 * _scipy.t.sf(abs(t), diff.n - 1))
    return PairedDifference(diff, t, p)


@dataclass(frozen=True)
class TwoSampleTest:
    """Ours against independent trials (published ones): two two-sided tests."""

    welch_t: float
    welch_p: float
    """Welch's t-test (unequal variances)."""
    mann_whitney_u: float
    """U of the first sample."""
    mann_whitney_p: float
    """Mann-Whitney U test (scipy's default method: exact for small samples without
    ties, else the normal approximation with tie and continuity corrections)."""

    def rejects(self, level: float = 0.01) -> bool:
        """Whether either test rejects equality at `level`."""
        return self.welch_p < level or self.mann_whitney_p < level


def two_sample_test(a: Sequence[float], b: Sequence[float]) -> TwoSampleTest:
    """Welch's t-test and the Mann-Whitney U test of `a` against `b`, both two-sided.

    NaN where a test is undefined (fewer than two values on a side; Welch with no
    spread in either sample, where equal constants get p = 1 and unequal ones p = 0).
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if a.size < 2 or b.size < 2:
        return TwoSampleTest(math.nan, math.nan, math.nan, math.nan)
    if a.std() == 0 and b.std() == 0:
        same = a[0] == b[0]
        t, p = (0.0, 1.0) if same else (math.copysign(math.inf, a[0] - b[0]), 0.0)
    else:
        welch = _scipy.ttest_ind(a, b, equal_var=False)
        t, p = float(welch.statistic), float(welch.pvalue)
    if np.all(np.concatenate([a, b]) == a[0]):
        u, pu = a.size * b.size / 2, 1.0
    else:
        mw = _scipy.mannwhitneyu(a, b, alternative="two-sided")
        u, pu = float(mw.statistic), float(mw.pvalue)
    return TwoSampleTest(t, p, u, pu)


def welch_interval(a: Sequence[float], b: Sequence[float], confidence: float = 0.95) -> Interval:
    """mean(a) - mean(b) of two independent samples, with Welch's interval (unequal
    variances, Welch-Satterthwaite degrees of freedom). `sd` is the standard error and
    `n` the smaller sample's size.

    The half-width is NaN with fewer than two values on a side, 0 with no spread in either.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if a.size == 0 or b.size == 0:
        return Interval(math.nan, math.nan, math.nan, 0)
    difference = float(a.mean() - b.mean())
    n = min(a.size, b.size)
    if n < 2:
        return Interval(difference, math.nan, math.nan, n)
    va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size
    se = math.sqrt(va + vb)
    if se == 0:
        return Interval(difference, 0.0, 0.0, n)
    dof = (va + vb) ** 2 / (va**2 / (a.size - 1) + vb**2 / (b.size - 1))
    return Interval(difference, float(_scipy.t.ppf(0.5 + confidence / 2, dof)) * se, se, n)
