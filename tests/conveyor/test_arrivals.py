"""Arrival sources: the paper's fixed sequence, seeded Bernoulli draws, parsing and errors."""

from __future__ import annotations

import numpy as np
import pytest

from taskstream.conveyor import PAPER_SEQUENCE, BernoulliArrivals, FixedArrivals, make_arrivals


def test_paper_sequence():
    assert PAPER_SEQUENCE == "111011111111110110111111111101"
    source = make_arrivals("paper")
    bits = source.draw(30, None)
    assert bits.tolist() == [int(c) for c in PAPER_SEQUENCE] and bits.sum() == 26
    assert source.draw(5, None).tolist() == [1, 1, 1, 0, 1]
    assert source.describe() == "paper"


def test_bernoulli_is_seeded():
    source = make_arrivals("bernoulli", p=0.3)
    assert source == BernoulliArrivals(0.3) and source.describe() == "bernoulli(0.3)"
    a = source.draw(2000, np.random.default_rng(1))
    b = source.draw(2000, np.random.default_rng(1))
    assert (a == b).all() and set(a.tolist()) == {0, 1}
    # 2000 draws: the mean is within 4 standard errors (0.041) of p; fixed seed, deterministic
    assert abs(a.mean() - 0.3) < 0.041
    assert make_arrivals("bernoulli", p=0.0).draw(50, np.random.default_rng(0)).sum() == 0
    assert make_arrivals("bernoulli", p=1.0).draw(50, np.random.default_rng(0)).sum() == 50


def test_fixed_sequences_from_strings_and_lists():
    assert make_arrivals("0110").draw(4).tolist() == [0, 1, 1, 0]
    assert make_arrivals([1, 0, 1]).draw(2).tolist() == [1, 0]
    assert make_arrivals((1, 1)) == FixedArrivals((1, 1))
    assert make_arrivals("0110").describe() == "0110"
    source = FixedArrivals((1, 0))
    assert make_arrivals(source) is source


@pytest.mark.parametrize("bad", ["", "sometimes", "0120", [], [0, 2], [1.0, 0.0], 3, None])
def test_bad_specs_name_arrivals(bad):
    with pytest.raises(ValueError, match="^arrivals"):
        make_arrivals(bad)


def test_bad_sources():
    for p in (-0.1, 1.5, "0.5", True):
        with pytest.raises(ValueError, match="^arrivals.p"):
            BernoulliArrivals(p)
    for bits in ((), (0, 2)):
        with pytest.raises(ValueError, match="^arrivals"):
            FixedArrivals(bits)
    with pytest.raises(ValueError, match="^arrivals.*horizon"):
        make_arrivals("101").draw(4)
