"""The belief filter against brute-force enumeration, and the prior's reading and draws.

The reference enumerates, with tests/reference.py's plain reading of the rules (exact
fractions, no kernel), every observation history of a fixed plan of joint actions and
its probability under each type; Bayes' rule on those is what the filter must give.
"""

from __future__ import annotations

import math
from dataclasses import replace
from fractions import Fraction

import numpy as np
import pytest
from scipy.stats import chisquare

from taskstream.conveyor import ConveyorConfig, ConveyorModel
from taskstream.conveyor.state import implied_tiredness
from taskstream.hidden import BeliefFilter, ImpossibleObservationError, Observation, TraitPrior
from tests import reference


def hidden_free(state):
    """The state as the robot sees it: tiredness set to 0."""
    return replace(state, human=replace(state.human, tiredness=0.0))


def enumerate_histories(config, prior, plan):
    """{(visible states, step 0 first): ([P(history | type k)], [type k's true state])}
    for every history of `plan` (joint action indices per step), every prefix included."""
    K = len(prior)
    start = ConveyorModel(config).initial_state()
    level = {(hidden_free(start),): ([Fraction(1)] * K, [start] * K)}
    out = dict(level)
    for ra, ha in plan:
        nxt = {}
        for history, (probs, states) in level.items():
            for k in range(K):
                if probs[k] == 0:
                    continue
                cfg = prior.type_config(config, k)
                for succ, p in reference.step_distribution(cfg, states[k], ra, ha).items():
                    key = (*history, hidden_free(succ))
                    entry = nxt.setdefault(key, ([Fraction(0)] * K, [None] * K))
                    entry[0][k] += probs[k] * p
                    entry[1][k] = succ
        level = nxt
        out.update(level)
    return out


N2 = ConveyorConfig(n=2, horizon=5)
N3 = ConveyorConfig(n=3, horizon=5)
CASES = [
    # (config, prior, plan of (robot, human) joint actions)
    (N2, TraitPrior.grid(lr_bias=[0, 1], fatigue_rate=([0.2, 0.9], [1, 3])),
     [(1, 1), (2, 2), (0, 0), (5, 1), (3, 0)]),
    (N2, TraitPrior.grid(human_follow_prob=[0.2, 0.7], lr_bias=([1, 0], [2, 1])),
     [(5, 0), (0, 1), (1, 3), (3, 5)]),
    (N3, TraitPrior.grid(lr_bias=[0, 2], human_follow_prob=[0.3, 0.8], fatigue_rate=[0.1, 0.5]),
     [(2, 2), (1, 0), (6, 2), (0, 1)]),
]  # fmt: skip


@pytest.mark.parametrize("config, prior, plan", CASES)
def test_filter_is_bayes_rule_on_every_history(config, prior, plan):
    histories = enumerate_histories(config, prior, plan)
    weights = [Fraction(float(w)) for w in prior.weights()]
    model = ConveyorModel(config)
    checked = 0
    for history, (probs, states) in histories.items():
        t = len(history) - 1
        if t == 0:
            continue
        belief = BeliefFilter(prior, config)
        start = model.initial_state()
        belief.reset(Observation.from_state(model, start))
        # replay the history: the observed states are any live type's true ones
        path = _true_path(histories, history)
        for step in range(1, t + 1):
            joint = plan[step - 1]
            seen = Observation.from_state(model, path[step], path[step - 1], joint)
            posterior = belief.update(seen)
        total = sum(w * p for w, p in zip(weights, probs, strict=True))
        bayes = [float(w * p / total) for w, p in zip(weights, probs, strict=True)]
        np.testing.assert_allclose(posterior, bayes, rtol=0, atol=1e-12)
        for k, state in enumerate(states):
            if probs[k] == 0:
                continue
            got = model.decode(belief.states[k])
            assert hidden_free(got) == hidden_free(state)
            assert math.isclose(got.human.tiredness, state.human.tiredness, rel_tol=1e-12)
            assert got.human.time_since_rest == state.human.time_since_rest
        checked += 1
    assert checked > 20  # the plan branches: the test covers many histories


def _true_path(histories, history):
    """The full states along `history`, from a type that produces all of it."""
    probs, _ = histories[history]
    k = next(i for i, p in enumerate(probs) if p > 0)
    return [histories[history[: i + 1]][1][k] for i in range(len(history))]


def test_states_follow_each_type_after_a_rest():
    """After a rest the tiredness is max(0, tau - 3): each type's own tau."""
    config = ConveyorConfig(n=2)
    prior = TraitPrior.grid(fatigue_rate=[0.3, 1.2])
    plan = [(5, 0), (5, 1), (5, 5)]  # the human works twice, then rests
    histories = enumerate_histories(config, prior, plan)
    rested = [h for h in histories if len(h) == 4 and h[-1].human.time_since_rest == 0]
    assert rested
    for history in rested:
        probs, states = histories[history]
        expected = [
            max(0.0, prior.type_config(config, k).max_tiredness * (1 - math.exp(-rate * 2)) - 3)
            for k, rate in enumerate([0.3, 1.2])
        ]
        assert [s.human.tiredness for s in states] == pytest.approx(expected, rel=1e-12)


# --- errors ----------------------------------------------------------------------------


def _started(config, prior):
    model = ConveyorModel(config)
    belief = BeliefFilter(prior, config)
    start = model.initial_state()
    belief.reset(Observation.from_state(model, start))
    return model, belief, start


def test_impossible_observation_names_the_step_and_leaves_the_filter():
    config = ConveyorConfig(n=3)
    prior = TraitPrior.grid(lr_bias=[0, 1])
    model, belief, start = _started(config, prior)
    # step 1: the human goes to cell 1 (lands on 1 or 0), the robot rests at home
    first = next(s for p, s, _ in model.transitions(start, 6, 1, arrival=0) if s.human.pos == 1)
    belief.update(Observation.from_state(model, first, start, (6, 1)))
    before = (belief.probabilities.copy(), belief.states.copy(), belief.step)
    # step 2: goto_0 cannot leave the human at cell 2 under either type
    second = replace(first, human=replace(first.human, pos=2), time_step=2)
    seen = replace(Observation.from_state(model, first, start, (6, 1)), time_step=2)
    seen = replace(seen, human_pos=2, last_human_action="goto_0", last_robot_action="rest")
    seen = replace(seen, human_time_since_rest=second.human.time_since_rest + 1)
    with pytest.raises(ImpossibleObservationError) as err:
        belief.update(seen)
    message = str(err.value)
    assert "step 2" in message and "\n" not in message
    np.testing.assert_array_equal(belief.probabilities, before[0])
    np.testing.assert_array_equal(belief.states, before[1])
    assert belief.step == before[2]
    assert np.all(np.isfinite(belief.probabilities))


def test_wrong_step_and_missing_actions_are_one_line_errors():
    config = ConveyorConfig(n=2)
    prior = TraitPrior.grid(lr_bias=[0, 1])
    model, belief, start = _started(config, prior)
    nxt = model.transitions(start, 5, 0, arrival=1)[0][1]
    good = Observation.from_state(model, nxt, start, (5, 0))
    for bad in (replace(good, time_step=2), replace(good, last_robot_action=None),
                replace(good, last_human_action=None)):  # fmt: skip
        with pytest.raises(ValueError, match="observation: got step") as err:
            belief.update(bad)
        assert "\n" not in str(err.value)
    with pytest.raises(ValueError, match="reset"):
        BeliefFilter(prior, config).update(good)
    assert belief.update(good).sum() == pytest.approx(1.0)


def test_reset_mid_trial_implies_each_types_tiredness():
    config = ConveyorConfig(n=2)
    prior = TraitPrior.grid(fatigue_rate=[0.1, 0.5], lr_bias=[0, 1])
    model = ConveyorModel(config)
    state = replace(model.initial_state(), time_step=4)
    state = replace(state, human=replace(state.human, time_since_rest=3))
    belief = BeliefFilter(prior, config)
    np.testing.assert_array_equal(belief.reset(Observation.from_state(model, state)),
                                  prior.weights())  # fmt: skip
    for k in range(len(prior)):
        want = implied_tiredness(3, prior.type_config(config, k))
        assert model.decode(belief.states[k]).human.tiredness == want
    assert belief.step == 4
    rested = replace(state, human=replace(state.human, time_since_rest=0))
    with pytest.raises(ValueError, match="observation.time_step: got 4") as err:
        belief.reset(Observation.from_state(model, rested))
    assert "\n" not in str(err.value)
    linear = replace(config, human={"model": "linear"})
    with pytest.raises(ValueError, match="observation.time_step"):
        BeliefFilter(prior, linear).reset(Observation.from_state(ConveyorModel(linear), state))


# --- the prior -------------------------------------------------------------------------

BAD_TABLES = [
    ([0.1], "hidden:"),
    ({}, "hidden:"),
    ({"speed": [1.0]}, "hidden.speed:"),
    ({"lr_bias": "all"}, "hidden.lr_bias:"),
    ({"fatigue_rate": "cells"}, "hidden.fatigue_rate:"),
    ({"fatigue_rate": {"weights": [1]}}, "hidden.fatigue_rate:"),
    ({"fatigue_rate": {"values": [0.1], "extra": 1}}, "hidden.fatigue_rate:"),
    ({"fatigue_rate": []}, "hidden.fatigue_rate.values:"),
    ({"fatigue_rate": ["fast"]}, "hidden.fatigue_rate.values:"),
    ({"fatigue_rate": [True]}, "hidden.fatigue_rate.values:"),
    ({"fatigue_rate": [0.1, 0.1]}, "hidden.fatigue_rate.values:"),
    ({"fatigue_rate": {"values": [0.1, 0.2], "weights": [1]}}, "hidden.fatigue_rate.weights:"),
    ({"fatigue_rate": {"values": [0.1], "weights": [-1]}}, "hidden.fatigue_rate.weights:"),
    ({"fatigue_rate": {"values": [0.1, 0.2], "weights": [0, 0]}}, "hidden.fatigue_rate.weights:"),
    ({"fatigue_rate": {"values": [0.1], "weights": [math.nan]}}, "hidden.fatigue_rate.weights:"),
    ({"fatigue_rate": {"values": [0.1], "weights": "1"}}, "hidden.fatigue_rate.weights:"),
    ({"lr_bias": [0, 7]}, "hidden.lr_bias:"),
    ({"human_follow_prob": [0.5, 1.5]}, "hidden.human_follow_prob:"),
    ({"fatigue_rate": [0.1, -0.2]}, "hidden.fatigue_rate:"),
]  # fmt: skip


@pytest.mark.parametrize("table, start", BAD_TABLES)
def test_from_table_refuses_bad_input_in_one_line(table, start):
    with pytest.raises(ValueError) as err:
        TraitPrior.from_table(table, ConveyorConfig(n=3))
    message = str(err.value)
    assert message.startswith(start), message
    assert "\n" not in message


def test_from_table_reads_cells_values_and_weights():
    config = ConveyorConfig(n=3)
    prior = TraitPrior.from_table(
        {"lr_bias": "cells", "fatigue_rate": {"values": [0.1, 0.4], "weights": [1, 3]}}, config
    )
    assert prior.types()[:3] == [
        {"lr_bias": 0, "fatigue_rate": 0.1},
        {"lr_bias": 0, "fatigue_rate": 0.4},
        {"lr_bias": 1, "fatigue_rate": 0.1},
    ]
    assert len(prior) == 6
    np.testing.assert_allclose(prior.weights(), [1 / 12, 3 / 12] * 3, rtol=1e-15)
    assert prior.type_config(config, 5).lr_bias == 2
    assert prior.type_config(config, 5).fatigue_rate == 0.4


def test_weights_are_the_product_of_the_marginals():
    prior = TraitPrior.grid(lr_bias=([0, 1, 2], [1, 1, 2]), human_follow_prob=([0.2, 0.9], [3, 1]))
    want = [a * b for a in (0.25, 0.25, 0.5) for b in (0.75, 0.25)]
    np.testing.assert_allclose(prior.weights(), want, rtol=1e-15)
    assert prior.weights().sum() == pytest.approx(1.0, abs=1e-15)


def test_draw_frequencies_match_the_weights():
    config = ConveyorConfig(n=3)
    prior = TraitPrior.grid(lr_bias=([0, 1, 2], [1, 2, 5]), fatigue_rate=([0.1, 0.4], [3, 1]))
    rng = np.random.default_rng(12)
    draws = 20_000
    counts = np.zeros(len(prior))
    for _ in range(draws):
        k, drawn = prior.draw(config, rng)
        counts[k] += 1
    assert drawn == prior.type_config(config, k)
    result = chisquare(counts, prior.weights() * draws)
    assert result.pvalue > 1e-3
    # a weight of 0 is never drawn
    never = TraitPrior.grid(lr_bias=([0, 1], [0, 1]))
    assert {never.draw(config, rng)[0] for _ in range(200)} == {1}


def test_mean_config_rounds_integer_traits_halves_down():
    config = ConveyorConfig(n=5)
    prior = TraitPrior.grid(lr_bias=[0, 1], fatigue_rate=([0.1, 0.4], [1, 2]))
    mean = prior.mean_config(config)
    assert mean.lr_bias == 0  # 0.5 rounds down
    assert mean.fatigue_rate == pytest.approx(0.3, rel=1e-15)
    assert TraitPrior.grid(lr_bias=([0, 3], [1, 2])).mean_config(config).lr_bias == 2
    assert TraitPrior.grid(lr_bias=[0, 2, 4]).mean_config(config).lr_bias == 2
    assert TraitPrior.grid(lr_bias=([0, 4], [3, 5])).mean_config(config).lr_bias == 2  # 2.5


def test_index_of_finds_each_type_and_refuses_others():
    config = ConveyorConfig(n=3)
    prior = TraitPrior.grid(lr_bias=[0, 2], fatigue_rate=[0.1, 0.3])
    for k in range(len(prior)):
        assert prior.index_of(prior.type_config(config, k)) == k
    near = replace(config, lr_bias=2, fatigue_rate=0.1 + 0.2 - 0.2)  # within 1e-12
    assert prior.index_of(near) == 2
    with pytest.raises(ValueError, match="hidden: the human") as err:
        prior.index_of(replace(config, lr_bias=1, fatigue_rate=0.1))
    assert "\n" not in str(err.value)
