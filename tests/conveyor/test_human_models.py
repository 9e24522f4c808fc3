"""The human models (docs/scenarios.md, "Human models") against plain readings.

The three-compartment fractions after k steps against a plain Euler integration of the
same ODE, its long-run fractions against the ODE's fixed point, its exact transitions
against tests/reference_humans.py and its sampler against its transitions (chi-square);
the toy linear model likewise; refusals in one line; the default scenario unchanged.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.stats import chisquare

from taskstream.conveyor import ConveyorConfig, ConveyorModel, ConveyorState, HumanState
from taskstream.conveyor.humans import LinearHuman, PaperHuman, ThreeCompartmentHuman
from tests import reference_humans

SIGNIFICANCE = 1e-4
THREE = ConveyorConfig(n=4, human={"model": "three_compartment"})
LINEAR = ConveyorConfig(n=4, human={"model": "linear", "rate": 0.75, "recovery": 2.0})


def test_the_default_human_is_the_papers_and_changes_nothing():
    default = ConveyorConfig()
    for same in (ConveyorConfig(human="paper"), ConveyorConfig(human={"model": "paper"})):
        assert same == default
        assert np.array_equal(same.params(), default.params())
    assert isinstance(default.human, PaperHuman)
    assert "human" not in default.to_dict()
    assert set(ConveyorModel().initial_state().to_dict()["human"]) == {
        "pos",
        "has_box",
        "tiredness",
        "time_since_rest",
    }


def test_a_model_round_trips_through_its_table_and_the_config_json():
    back = ConveyorConfig.from_dict(json.loads(json.dumps(THREE.to_dict())))
    assert back == THREE and back.human == ThreeCompartmentHuman()
    assert ConveyorConfig(human=json.dumps(LINEAR.human.to_spec())).human == LinearHuman(0.75, 2.0)


def _play(model: ConveyorModel, actions, seed: int):
    """States along a fixed list of human actions (robot resting), each with whether the
    human's rest took effect."""
    rng = np.random.default_rng(seed)
    state = model.initial_state()
    states = [(state, None)]
    for human_action in actions:
        state, _, info = model.step(state, "rest", human_action, rng)
        states.append((state, info.human_rested))
    return states


def test_three_compartment_fractions_follow_a_plain_euler_integration():
    model = ConveyorModel(THREE)
    actions = ["goto_1", "pickup", "goto_drop", "putdown"] * 6 + ["rest"] * 5 + ["goto_3"] * 4
    states = _play(model, actions, seed=3)
    ma, mf = 0.0, 0.0
    for k in range(1, len(states)):
        state, rested = states[k]
        ma, mf = reference_humans.three_compartment_step(THREE.human, ma, mf, rested)
        assert state.human.active == pytest.approx(ma, abs=1e-12), k
        assert state.human.fatigued == pytest.approx(mf, abs=1e-12), k
        assert state.human.tiredness == THREE.max_tiredness * state.human.fatigued
        assert 0.0 <= state.human.resting <= 1.0
    assert any(r for _, r in states[1:]) and not all(r for _, r in states[1:])
    assert states[24][0].human.fatigued > states[29][0].human.fatigued  # rest recovers


def test_three_compartment_long_work_reaches_the_odes_fixed_point():
    """Sustained work at a load above what the muscle can hold settles where every flow
    balances: C = F MA = R MF and C = L MR, so MA = 1 / (1 + F / L + F / R)."""
    human = ThreeCompartmentHuman()
    model = ConveyorModel(ConveyorConfig(n=2, human=human))
    state = _play(model, ["goto_0"] * 400, seed=1)[-1][0]
    f, r, gain = human.fatigue, human.recovery, human.gain
    active = 1.0 / (1.0 + f / gain + f / r)
    assert state.human.active == pytest.approx(active, rel=1e-6)
    assert state.human.fatigued == pytest.approx(active * f / r, rel=1e-6)


def _mid_trial_state(config: ConveyorConfig) -> ConveyorState:
    model = ConveyorModel(config)
    state = _play(model, ["goto_2", "goto_0", "pickup", "goto_drop"] * 3, seed=5)[-1][0]
    return state


def _match(kernel_rows, plain_rows):
    """Pair each kernel (p, state) with the plain reading's outcomes of that state (equal
    discrete fields, reals within 1e-12), and compare the summed probabilities."""

    def key(state: ConveyorState):
        h = state.human
        return (state.belt, h.pos, h.has_box, h.time_since_rest, state.robot, state.packed)

    plain: dict = {}
    for p, state in plain_rows:
        plain.setdefault(key(state), []).append((p, state))
    assert len(kernel_rows) == len(plain)
    for p, state, _ in kernel_rows:
        group = plain[key(state)]
        for _, other in group:
            assert state.human.tiredness == pytest.approx(other.human.tiredness, abs=1e-12)
            for name in ("active", "fatigued"):
                mine, theirs = getattr(state.human, name), getattr(other.human, name)
                assert (mine is None) == (theirs is None)
                if mine is not None:
                    assert mine == pytest.approx(theirs, abs=1e-12)
        assert p == pytest.approx(float(sum(q for q, _ in group)), abs=1e-12)


@pytest.mark.parametrize("config", [THREE, LINEAR], ids=["three_compartment", "linear"])
@pytest.mark.parametrize("human_action", ["goto_3", "rest", "putdown"])
def test_transitions_match_the_plain_reading(config, human_action):
    model = ConveyorModel(config)
    state = _mid_trial_state(config)
    assert state.human.tiredness > 0
    rows = model.transitions(state, "goto_1", human_action)
    assert sum(p for p, _, _ in rows) == pytest.approx(1.0, abs=1e-12)
    h = model.action_index(human_action)
    _match(rows, reference_humans.step_distribution(config, state, model.action_index("goto_1"), h))


def test_the_fatigued_fraction_sets_the_failure_chance():
    state = _mid_trial_state(THREE)
    assert state.human.pos == "drop"
    failed = [
        p
        for p, nxt, _ in ConveyorModel(THREE).transitions(state, "rest", "goto_3")
        if nxt.human.pos == state.human.pos
    ]
    chance = THREE.max_tiredness * state.human.fatigued / THREE.failure_divisor
    assert sum(failed) == pytest.approx(chance, abs=1e-12)


def test_three_compartment_sampler_matches_its_transitions_chi_square():
    model = ConveyorModel(THREE)
    state = _mid_trial_state(THREE)
    exact = {s: p for p, s, _ in model.transitions(state, "goto_2", "goto_3")}
    rng = np.random.default_rng(77)
    counts = dict.fromkeys(exact, 0)
    draws = 20000
    for _ in range(draws):
        nxt = model.step(state, "goto_2", "goto_3", rng)[0]
        assert nxt in counts, nxt
        counts[nxt] += 1
    observed = [counts[s] for s in exact]
    expected = [exact[s] * draws for s in exact]
    assert len(exact) > 4 and min(expected) >= 5
    assert chisquare(observed, expected).pvalue > SIGNIFICANCE


def test_states_with_fractions_round_trip_through_json():
    model = ConveyorModel(THREE)
    state = _mid_trial_state(THREE)
    data = json.loads(json.dumps(state.to_dict()))
    assert {"active", "fatigued"} <= set(data["human"])
    assert model.state_from_dict(data) == state
    assert model.decode(model.encode(state)) == state
    assert model.initial_state().human.resting == 1.0


@pytest.mark.parametrize(
    ("config", "edit", "words"),
    [
        (THREE, lambda h: h.pop("fatigued"), "human: missing ['fatigued']"),
        (THREE, lambda h: h.update(active=0.7, fatigued=0.4), "human.active and human.fatigued"),
        (THREE, lambda h: h.update(fatigued=-0.1), "human.fatigued: got -0.1"),
        (THREE, lambda h: h.update(tiredness=3.0), "human.tiredness: got 3.0 with human.fatigued"),
        (ConveyorConfig(n=4), lambda h: h.update(active=0.1), "unknown ['active']"),
    ],
)
def test_impossible_states_are_refused_in_one_line(config, edit, words):
    state = _mid_trial_state(THREE)
    data = state.to_dict()
    if not config.human.FRACTIONS:
        data = ConveyorModel(config).initial_state().to_dict()
    edit(data["human"])
    with pytest.raises(ValueError) as err:
        ConveyorState.from_dict(data, config)
    assert words in str(err.value) and "\n" not in str(err.value)


def test_python_states_are_checked_against_the_model():
    with pytest.raises(ValueError, match=r"^human.active: got 0.2; allowed: none"):
        ConveyorModel().encode(ConveyorState(belt=(0,) * 5, human=HumanState(active=0.2)))


@pytest.mark.parametrize(
    ("human", "words"),
    [
        ({"model": "three_compartment", "fatigue": -1}, "human.fatigue: got -1; allowed:"),
        ({"model": "three_compartment", "work_load": 0}, "human.work_load: got 0; allowed:"),
        ({"model": "three_compartment", "F": 0.01}, "human.F: unknown key"),
        ({"model": "three_compartment", "substep_seconds": 0.5}, "human.substep_seconds: got 0.5"),
        ({"model": "tired"}, "human.model: got 'tired'; allowed: 'paper'"),
        ({"model": "linear", "rate": "fast"}, "human.rate: got 'fast'"),
        (3, "human: got 3; allowed:"),
    ],
)
def test_bad_models_are_one_line_naming_the_field(human, words):
    with pytest.raises(ValueError) as err:
        ConveyorConfig(human=human)
    assert str(err.value).startswith(words) and "\n" not in str(err.value)


def test_the_paper_models_rule_fields_are_refused_with_another_model():
    with pytest.raises(ValueError, match=r"^human: got model 'three_compartment' with tiredness"):
        ConveyorConfig.preset("boxpusher", n=5, human="three_compartment")


def test_dynamic_programming_refuses_a_human_whose_state_is_not_finite_and_solves_others():
    from taskstream.exact import check_size, exact_values

    with pytest.raises(ValueError) as err:
        check_size(ConveyorConfig(n=3, human="three_compartment"))
    assert str(err.value).startswith("human: got three_compartment(") and "\n" not in str(err.value)
    values = exact_values(ConveyorConfig(n=2, horizon=6, human="linear"), "bernoulli")
    tireless = exact_values(
        ConveyorConfig(n=2, horizon=6, human={"model": "linear", "rate": 0.0}), "bernoulli"
    )
    assert values["optimum"]["total_reward"] < tireless["optimum"]["total_reward"]
