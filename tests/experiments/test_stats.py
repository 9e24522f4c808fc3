"""Interval arithmetic and paired tests, against scipy."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from taskstream.experiments import mean_interval, paired_difference


@pytest.mark.parametrize("n", [2, 3, 10, 50])
def test_mean_interval_equals_scipys_t_interval(n):
    x = np.random.default_rng(n).normal(3.0, 2.0, n)
    ours = mean_interval(x)
    low, high = stats.t.interval(0.95, n - 1, loc=x.mean(), scale=stats.sem(x))
    assert ours.mean == pytest.approx(x.mean(), rel=1e-12)
    assert ours.low == pytest.approx(low, rel=1e-10)
    assert ours.high == pytest.approx(high, rel=1e-10)
    assert ours.sd == pytest.approx(np.std(x, ddof=1), rel=1e-12)
    assert ours.n == n


def test_other_confidence_levels():
    x = [1.0, 4.0, 2.5, 3.0, 7.0]
    low, high = stats.t.interval(0.9, 4, loc=np.mean(x), scale=stats.sem(x))
    assert mean_interval(x, 0.9).half_width == pytest.approx((high - low) / 2, rel=1e-10)


@pytest.mark.parametrize("n", [3, 12, 50])
def test_paired_difference_equals_scipys_ttest_rel(n):
    rng = np.random.default_rng(100 + n)
    a = rng.normal(10, 3, n)
    b = a - rng.normal(0.8, 1.5, n)
    ours = paired_difference(a, b)
    test = stats.ttest_rel(a, b)
    assert ours.t == pytest.approx(test.statistic, rel=1e-10)
    assert ours.p_value == pytest.approx(test.pvalue, rel=1e-8)
    low, high = stats.t.interval(0.95, n - 1, loc=np.mean(a - b), scale=stats.sem(a - b))
    assert (ours.difference.low, ours.difference.high) == (
        pytest.approx(low, rel=1e-10),
        pytest.approx(high, rel=1e-10),
    )


def test_degenerate_samples():
    one = mean_interval([2.0])
    assert one.mean == 2.0 and math.isnan(one.half_width)
    assert one.format() == "2.00"
    assert mean_interval([]).n == 0
    same = paired_difference([1, 2, 3], [1, 2, 3])
    assert same.difference.mean == 0 and same.p_value == 1.0
    shifted = paired_difference([2, 3, 4], [1, 2, 3])
    assert shifted.difference.mean == 1 and shifted.p_value == 0.0
    assert math.isnan(paired_difference([1.0], [0.0]).p_value)
    with pytest.raises(ValueError, match="equal"):
        paired_difference([1, 2], [1])


def test_format():
    assert mean_interval([1.0, 2.0, 3.0]).format(1) == "2.0 ± 2.5"
