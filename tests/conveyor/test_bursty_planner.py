"""The bursty process as a planner model: the regime in the state, its exact transitions
against a plain reading, the sampler (chi-square), the long-run rate against its closed
form, the state's JSON, and the exact solve's refusal."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chisquare

from taskstream.conveyor import (
    ConveyorConfig,
    ConveyorModel,
    ConveyorState,
    HumanState,
    RobotState,
    kernel,
)
from taskstream.conveyor.layout import REGIME
from taskstream.exact import solve
from tests import reference
from tests.strategies import assert_same_distribution

BURSTY = {"process": "bursty", "calm": 0.3, "busy": 0.9, "to_busy": 0.2, "to_calm": 0.1}
CONFIG = ConveyorConfig(n=3, planner_arrivals=BURSTY)
MODEL = ConveyorModel(CONFIG)
SIGNIFICANCE = 1e-4


def _state(regime: int) -> ConveyorState:
    return ConveyorState(
        belt=(1, 0, 1),
        human=HumanState(pos=1, has_box=False, tiredness=0.5, time_since_rest=0),
        robot=RobotState(pos=0, has_box=False),
        time_step=5,
        regime=regime,
    )


@pytest.mark.parametrize("regime", [0, 1])
@pytest.mark.parametrize("arrival", [None, 0, 1])
@pytest.mark.parametrize(("robot", "human"), [(1, 2), (3, 0), (5, 6), (2, 3)])
def test_transitions_equal_the_plain_reading(regime, arrival, robot, human):
    state = _state(regime)
    rows = MODEL.transitions(state, robot, human, arrival=arrival)
    assert sum(p for p, _, _ in rows) == pytest.approx(1.0, abs=1e-12)
    expected = reference.bursty_step_distribution(CONFIG, state, robot, human, arrival)
    assert_same_distribution(rows, expected)


def test_the_arrival_follows_the_regime_and_the_switch_is_independent():
    for regime, rate, switch in ((0, 0.3, 0.2), (1, 0.9, 0.1)):
        rows = MODEL.transitions(_state(regime), 6, 6)  # both rest: only the belt moves
        joint = {}
        for p, s, _ in rows:
            key = (s.belt[-1], s.regime != regime)
            joint[key] = joint.get(key, 0.0) + p
        for arrived in (0, 1):
            for switched in (False, True):
                pa = rate if arrived else 1 - rate
                ps = switch if switched else 1 - switch
                assert joint[(arrived, switched)] == pytest.approx(pa * ps, abs=1e-12)


@pytest.mark.parametrize("regime", [0, 1])
def test_sampler_matches_transitions_chi_square(regime):
    state = _state(regime)
    exact = {s: p for p, s, _ in MODEL.transitions(state, 1, 2)}
    rng = np.random.default_rng(77 + regime)
    counts = dict.fromkeys(exact, 0)
    draws = 40000
    for _ in range(draws):
        nxt, _, _ = MODEL.step(state, 1, 2, rng)
        counts[nxt] += 1
    observed = np.array([counts[s] for s in exact], dtype=float)
    expected = np.array([exact[s] * draws for s in exact])
    assert len(exact) > 4 and expected.min() >= 5
    assert chisquare(observed, expected).pvalue > SIGNIFICANCE


@pytest.mark.parametrize("arrival", [None, 0, 1])
def test_the_sampler_draws_four_uniforms_a_step_under_the_bursty_model(arrival):
    rng = np.random.default_rng(5)
    MODEL.step(_state(0), 1, 2, rng, arrival=arrival)
    reference_rng = np.random.default_rng(5)
    reference_rng.random(4)
    assert rng.random() == reference_rng.random()


def test_the_long_run_arrival_rate_and_busy_share_match_the_closed_form():
    process = CONFIG.planner_arrivals
    p = MODEL.params
    s = MODEL.encode(MODEL.initial_state())
    rng = np.random.default_rng(11)
    steps, arrived, busy = 100_000, 0, 0
    rest = CONFIG.n + 3
    for _ in range(steps):
        busy += s[REGIME]
        events = kernel.sample_step(s, s, rest, rest, p, rng, kernel.ARRIVAL_RANDOM)
        arrived += (events & kernel.EV_ARRIVAL) != 0
    # the chain's correlation (1 - to_busy - to_calm = 0.7) inflates the variance of a mean
    # about (1 + 0.7) / (1 - 0.7) = 5.7 times: 0.02 is above 5 standard errors
    assert busy / steps == pytest.approx(process.stationary_busy, abs=0.02)
    assert arrived / steps == pytest.approx(process.stationary_rate, abs=0.02)


@pytest.mark.parametrize("human", [None, {"model": "linear", "rate": 0.5}])
def test_a_regime_that_changes_nothing_gives_the_bernoulli_distribution(human):
    """Also with a human model whose block follows the bursty table in the parameters."""
    flat = {"process": "bursty", "calm": 0.6, "busy": 0.6, "to_busy": 0.3, "to_calm": 0.4}
    bursty = ConveyorModel(ConveyorConfig(n=3, planner_arrivals=flat, human=human))
    plain = ConveyorModel(ConveyorConfig(n=3, p_arrival=0.6, human=human))
    state = _state(0)
    merged = {}
    for p, s, _ in bursty.transitions(state, 1, 2):
        key = ConveyorState(s.belt, s.human, s.robot, s.packed, s.missed, s.time_step)
        merged[key] = merged.get(key, 0.0) + p
    for p, s, _ in plain.transitions(ConveyorState(**{**state.__dict__, "regime": None}), 1, 2):
        assert merged.pop(s) == pytest.approx(p, abs=1e-12)
    assert not merged


def test_the_state_carries_the_regime_in_its_row_and_json():
    start = MODEL.initial_state()
    assert start.regime == 1  # stationary start: the likelier regime, busy (2/3)
    busy_start = ConveyorModel(ConveyorConfig(n=3, planner_arrivals={**BURSTY, "start": "busy"}))
    assert busy_start.initial_state().regime == 1
    state = _state(1)
    row = MODEL.encode(state)
    assert row[REGIME] == 1 and MODEL.decode(row) == state
    data = state.to_dict()
    assert data["regime"] == 1
    assert ConveyorState.from_dict(data, CONFIG) == state
    assert "regime" not in ConveyorModel(ConveyorConfig(n=3)).initial_state().to_dict()
    with pytest.raises(ValueError, match=r"^regime: got 2; allowed: 0 \(calm\) or 1 \(busy\)$"):
        MODEL.encode(ConveyorState(**{**state.__dict__, "regime": 2}))
    with pytest.raises(ValueError, match="^regime: got 1; allowed: none"):
        ConveyorModel(ConveyorConfig(n=3)).encode(state)
    with pytest.raises(ValueError, match=r"^state: missing \['regime'\]"):
        ConveyorState.from_dict({k: v for k, v in data.items() if k != "regime"}, CONFIG)


def test_default_parameters_and_states_are_as_before():
    p = ConveyorConfig().params()
    assert len(p) == 19 and p[18] == 0
    assert ConveyorConfig().planner_probabilities().tolist() == [0.8]
    assert ConveyorModel().initial_state().regime is None


def test_the_exact_solve_refuses_the_bursty_model_in_one_line():
    with pytest.raises(ValueError, match=r"^planner_arrivals: got bursty\(.*not in the solver's"):
        solve(ConveyorConfig(n=1, horizon=2, planner_arrivals=BURSTY))


def test_a_trial_on_the_bursty_stream_shows_the_planner_the_streams_regime():
    import taskstream as ts

    """Each decision's state carries the regime the stream is in for the step to come,
    and the arrivals are the stream's own (the same draws as without a planner model)."""
    from taskstream.episode import trial_streams

    bursty = dict(process="bursty", calm=0.3, busy=0.95, to_busy=0.1, to_calm=0.2)
    model = ts.ConveyorModel(ts.ConveyorConfig(n=3, planner_arrivals=bursty))
    seen = []

    class Rests:
        def act(self, state):
            seen.append(state.regime)
            return "rest", "rest"

    record = ts.run_episode(model, Rests(), bursty, seed=3)
    bits, regimes = ts.make_arrivals(bursty, 0.8).draw_with_regimes(30, trial_streams(3)[0])
    assert seen == list(regimes)
    assert record.arrived == int(bits.sum())
    plain = ts.run_episode(ts.ConveyorModel(ts.ConveyorConfig(n=3)), Rests(), bursty, seed=3)
    assert plain.arrived == record.arrived
