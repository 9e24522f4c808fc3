"""The bursty process against plain readings: its documented draw order, its exact
marginals, the closed-form long-run rate, and chi-square checks of its sampler."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from taskstream.conveyor import BurstyArrivals, make_arrivals

BURSTY = {"process": "bursty", "calm": 0.3, "busy": 0.95, "to_busy": 0.1, "to_calm": 0.2}


def plain_draw(calm, busy, to_busy, to_calm, start_busy, horizon, rng):
    """The docstring's reading: u_0 picks step 1's regime, then per step the arrival's
    uniform and the switch's uniform."""
    u = list(rng.random(1 + 2 * horizon))
    busy_now = u.pop(0) < start_busy
    bits, regimes = [], []
    for _ in range(horizon):
        regimes.append(int(busy_now))
        bits.append(int(u.pop(0) < (busy if busy_now else calm)))
        if u.pop(0) < (to_calm if busy_now else to_busy):
            busy_now = not busy_now
    return bits, regimes


def test_a_table_builds_the_process_and_seeds_repeat():
    process = make_arrivals(BURSTY)
    assert process == BurstyArrivals(0.3, 0.95, 0.1, 0.2)
    a = process.draw(500, np.random.default_rng(7))
    assert (a == process.draw(500, np.random.default_rng(7))).all()
    assert not (a == process.draw(500, np.random.default_rng(8))).all()
    assert set(a.tolist()) == {0, 1} and a.dtype == np.int64


@pytest.mark.parametrize("start", ["stationary", "calm", "busy"])
def test_the_sampler_is_the_documented_draw_order(start):
    process = BurstyArrivals(0.3, 0.95, 0.1, 0.2, start)
    bits, regimes = process.draw_with_regimes(200, np.random.default_rng(3))
    start_busy = {"stationary": 0.1 / 0.3, "calm": 0.0, "busy": 1.0}[start]
    want = plain_draw(0.3, 0.95, 0.1, 0.2, start_busy, 200, np.random.default_rng(3))
    assert (bits.tolist(), regimes.tolist()) == want


def test_stationary_rate_is_the_closed_form():
    process = make_arrivals(BURSTY)
    # pi_busy = to_busy / (to_busy + to_calm) = 1/3; rate = 2/3 * 0.3 + 1/3 * 0.95
    assert process.stationary_busy == pytest.approx(1 / 3)
    assert process.stationary_rate == pytest.approx(2 / 3 * 0.3 + 1 / 3 * 0.95)


def test_every_step_has_the_exact_marginal_rate():
    """P(box at step t) = start distribution . P^(t-1) . rates; over 20,000 independent
    trials each step's mean is within 4.5 standard errors (fixed seed, deterministic)."""
    for start, start_busy in (("stationary", 1 / 3), ("calm", 0.0)):
        process = BurstyArrivals(0.3, 0.95, 0.1, 0.2, start)
        rng = np.random.default_rng(11)
        trials = np.array([process.draw(12, rng) for _ in range(20_000)])
        chain = np.array([[0.9, 0.1], [0.2, 0.8]])
        dist = np.array([1 - start_busy, start_busy])
        for t in range(12):
            exact = dist @ np.array([0.3, 0.95])
            se = math.sqrt(exact * (1 - exact) / len(trials))
            assert abs(trials[:, t].mean() - exact) < 4.5 * se, (start, t)
            dist = dist @ chain
        if start == "stationary":
            assert dist @ np.array([0.3, 0.95]) == pytest.approx(process.stationary_rate)


def test_a_long_run_averages_to_the_stationary_rate():
    """The mean of one run of N steps is within 4 asymptotic standard errors, with the
    MMBP's variance sigma^2 = m(1-m) + 2 (busy-calm)^2 pi_c pi_b lambda / (1-lambda),
    lambda = 1 - to_busy - to_calm the chain's second eigenvalue."""
    process = make_arrivals(BURSTY)
    n = 400_000
    bits = process.draw(n, np.random.default_rng(5))
    m, pb = process.stationary_rate, process.stationary_busy
    lam = 1 - 0.1 - 0.2
    sigma2 = m * (1 - m) + 2 * (0.95 - 0.3) ** 2 * (1 - pb) * pb * lam / (1 - lam)
    assert abs(bits.mean() - m) < 4 * math.sqrt(sigma2 / n)


def test_chi_square_of_the_transitions_and_of_the_arrivals_given_the_regime():
    process = make_arrivals(BURSTY)
    bits, regimes = process.draw_with_regimes(200_000, np.random.default_rng(9))
    here, after = regimes[:-1], regimes[1:]
    for regime, switch in ((0, 0.1), (1, 0.2)):
        moves = after[here == regime]
        switched = int((moves != regime).sum())
        counts = [len(moves) - switched, switched]
        expected = [len(moves) * (1 - switch), len(moves) * switch]
        assert stats.chisquare(counts, expected).pvalue > 0.001
    for regime, rate in ((0, 0.3), (1, 0.95)):
        arrivals = bits[regimes == regime]
        counts = [len(arrivals) - int(arrivals.sum()), int(arrivals.sum())]
        assert (
            stats.chisquare(counts, [len(arrivals) * (1 - rate), len(arrivals) * rate]).pvalue
            > 0.001
        )


def test_no_switching_keeps_the_start_regime():
    stuck = BurstyArrivals(0.0, 1.0, 0.0, 0.0, start="busy")
    assert stuck.draw(50, np.random.default_rng(0)).sum() == 50
    assert (
        BurstyArrivals(0.0, 1.0, 0.0, 0.0, start="calm").draw(50, np.random.default_rng(0)).sum()
        == 0
    )


@pytest.mark.parametrize(
    ("change", "says"),
    [
        ({"calm": 1.5}, "arrivals.calm: got 1.5; allowed: a number from 0 to 1"),
        ({"to_calm": -0.1}, "arrivals.to_calm: got -0.1"),
        ({"busy": "high"}, "arrivals.busy: got 'high'"),
        ({"start": "lunch"}, "arrivals.start: got 'lunch'; allowed: 'stationary', 'calm', 'busy'"),
        (
            {"to_busy": 0.0, "to_calm": 0.0},
            "arrivals.start: got 'stationary' with to_busy = to_calm = 0",
        ),
        ({"rate": 0.5}, "arrivals.rate: unknown key for process 'bursty'; allowed: process, calm"),
    ],
)
def test_bad_parameters_are_one_line_naming_the_field(change, says):
    with pytest.raises(ValueError) as caught:
        make_arrivals({**BURSTY, **change})
    assert says in str(caught.value) and "\n" not in str(caught.value)


def test_missing_parameters_are_named():
    with pytest.raises(ValueError, match="needs to_busy, to_calm"):
        make_arrivals({"process": "bursty", "calm": 0.3, "busy": 0.9})
