"""Means with Student-t intervals, and paired differences with their t-tests.

SPEC.md: intervals are 95% intervals of the mean over trials (Student t). Trials of
two allocators with the same index share their environment randomness (seeds.py),
so allocators are compared by the mean of their per-trial differences.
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
