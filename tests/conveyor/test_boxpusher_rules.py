"""The authors' code's rules (the rule fields of `ConveyorConfig`, `preset("boxpusher")`):
`ConveyorModel.transitions` against the plain reading in tests/reference.py, for the preset
and for each rule field switched on or off alone; hand-worked cases of each rule; the
sampler against `transitions`; states at the shared rest location in JSON."""

from __future__ import annotations

import json
import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.stats import chisquare

from taskstream.conveyor import ConveyorConfig, ConveyorModel, ConveyorState, HumanState, RobotState
from taskstream.conveyor.config import RULES
from taskstream.conveyor.state import validate_state
from tests import reference
from tests.strategies import assert_same_distribution

TOL = 1e-12
SIZES = (1, 2, 3, 5)
PRESET5 = ConveyorModel(ConveyorConfig.preset("boxpusher", n=5))
A5 = {name: i for i, name in enumerate(PRESET5.action_names)}

# --- the configurations under test ---------------------------------------------------------


def _on_alone(field: str, n: int) -> ConveyorConfig:
    """The defaults with one field at the authors' value (resting needs the shared rest
    location, the only one it can be at)."""
    values = {field: RULES[field][1]}
    if field == "resting":
        values["rest_location"] = "shared"
    return ConveyorConfig(n=n, **values)


def _off_alone(field: str, n: int) -> ConveyorConfig:
    """The preset with one field back at docs/scenario.md's value (without a shared rest location,
    resting can only be by the rest action)."""
    values = {field: RULES[field][0]}
    if field == "rest_location":
        values["resting"] = "rest_action"
    return ConveyorConfig.preset("boxpusher", n=n, **values)


VARIANTS = (
    [("preset", lambda n: ConveyorConfig.preset("boxpusher", n=n))]
    + [(f"on:{f}", lambda n, f=f: _on_alone(f, n)) for f in RULES]
    + [(f"off:{f}", lambda n, f=f: _off_alone(f, n)) for f in RULES]
)


def test_the_variants_differ_from_their_base_in_the_one_field():
    for name, make in VARIANTS:
        config = make(5)
        if name.startswith("on:"):
            changed = set(config.rule_differences())
            expected = {name[3:]} | ({"rest_location"} if name == "on:resting" else set())
            assert changed == expected, name
        elif name.startswith("off:"):
            changed = set(config.rule_differences(ConveyorConfig.preset("boxpusher", n=5)))
            expected = {name[4:]} | ({"resting"} if name == "off:rest_location" else set())
            assert changed == expected, name


# --- states where the rules allow the rest location ------------------------------------------


def implied(config: ConveyorConfig, since: int) -> float:
    """The tiredness that `since` steps without rest give (the reference's fatigue rule);
    0 for a count of 0."""
    if since == 0:
        return 0.0
    return reference.fatigue_ruled(config, HumanState(time_since_rest=since - 1), False)[0]


@st.composite
def ruled_states(draw, config: ConveyorConfig) -> ConveyorState:
    """A state a trial under `config` can reach: "rest" positions where it allows them
    (both agents there together too); the tiredness its time since rest gives (after a
    rest, a count of 0: up to max_tiredness - rest_recovery, an integer under integer
    values); the count at most the time step; a human at the rest location has rested
    when resting is by being there."""
    n = config.n
    human_spots = [*range(n), "drop", "human_home"] + (
        ["rest"] * 2 if config.human_uses_rest else []
    )
    robot_spots = [*range(n), "drop", "robot_home"] + (
        ["rest"] * 2 if config.robot_uses_rest else []
    )
    human_pos = draw(st.sampled_from(human_spots))
    robot_pos = draw(st.sampled_from([p for p in robot_spots if p != human_pos or p == "rest"]))
    since = draw(st.one_of(st.integers(0, 13), st.integers(0, 60)))
    if human_pos == "rest" and config.resting == "at_rest_location":
        since = 0
    high = max(0.0, config.max_tiredness - config.rest_recovery)
    if since > 0:
        tiredness = implied(config, since)
    elif config.tiredness_values == "integer":
        tiredness = draw(st.one_of(st.integers(0, int(high)), st.integers(0, int(high)).map(float)))
    else:
        tiredness = draw(st.one_of(st.sampled_from([0.0, high]), st.floats(0.0, high)))
    return ConveyorState(
        belt=tuple(draw(st.lists(st.integers(0, 1), min_size=n, max_size=n))),
        human=HumanState(
            pos=human_pos,
            has_box=draw(st.booleans()),
            tiredness=tiredness,
            time_since_rest=since,
        ),
        robot=RobotState(pos=robot_pos, has_box=draw(st.booleans())),
        packed=draw(st.integers(0, 40)),
        missed=draw(st.integers(0, 40)),
        time_step=since + draw(st.integers(0, 30)),
    )


def check_all_joint_actions(model: ConveyorModel, s: ConveyorState, arrival=None) -> None:
    k = model.n_actions
    for ra in range(k):
        for ha in range(k):
            rows = model.transitions(s, ra, ha, arrival=arrival)
            ref = reference.step_distribution_ruled(model.config, s, ra, ha, arrival)
            assert sum(ref.values()) == 1  # exact fractions
            try:
                assert_same_distribution(rows, ref)
            except AssertionError as err:
                raise AssertionError(
                    f"{model.config.rule_differences()} {s} robot {model.action_name(ra)} "
                    f"human {model.action_name(ha)}: {err}"
                ) from None
            for _, nxt, r in rows:
                assert r == pytest.approx(reference.reward(model.config, nxt), abs=TOL)


_EXAMPLES = {1: 60, 2: 40, 3: 30, 5: 20}


@pytest.mark.parametrize("n", SIZES)
@pytest.mark.parametrize("variant", [name for name, _ in VARIANTS])
def test_transitions_equal_the_reference(variant, n):
    model = ConveyorModel(dict(VARIANTS)[variant](n))

    @settings(
        max_examples=_EXAMPLES[n], deadline=None, suppress_health_check=[HealthCheck.too_slow]
    )
    @given(data=st.data())
    def run(data):
        s = data.draw(ruled_states(model.config))
        check_all_joint_actions(model, s, data.draw(st.sampled_from([None, 0, 1])))

    run()


def test_with_every_field_at_its_default_the_reading_is_spec_md():
    config = ConveyorConfig(n=3, lr_bias=1)
    s = ConveyorState(
        belt=(1, 0, 1),
        human=HumanState(pos=0, has_box=False, tiredness=2.5, time_since_rest=4),
        robot=RobotState(pos=2, has_box=True),
        time_step=3,
    )
    for ra in range(7):
        for ha in range(7):
            assert reference.step_distribution_ruled(
                config, s, ra, ha
            ) == reference.step_distribution(config, s, ra, ha)


@pytest.mark.parametrize("n", SIZES)
@pytest.mark.parametrize("variant", [name for name, _ in VARIANTS])
def test_initial_state(variant, n):
    config = dict(VARIANTS)[variant](n)
    model = ConveyorModel(config)
    assert model.initial_state() == reference.initial_state_ruled(config)
    validate_state(model.initial_state(), config)


# --- hand-worked cases -----------------------------------------------------------------------


def state(
    belt=(0, 0, 0, 0, 0),
    hpos=0,
    hbox=False,
    tired=None,
    since=0,
    rpos="rest",
    rbox=False,
    packed=0,
    t=None,
    config=PRESET5.config,
):
    """A state; by default with the tiredness its count gives and as many steps as it."""
    tired = implied(config, since) if tired is None else tired
    t = since if t is None else t
    return ConveyorState(
        belt=tuple(belt),
        human=HumanState(pos=hpos, has_box=hbox, tiredness=tired, time_since_rest=since),
        robot=RobotState(pos=rpos, has_box=rbox),
        packed=packed,
        time_step=t,
    )


def dist(model, s, robot, human, arrival=0):
    out = {}
    for p, nxt, _ in model.transitions(s, robot, human, arrival=arrival):
        assert nxt not in out
        out[nxt] = p
    return out


def marginal(d, getter):
    out = {}
    for s, p in d.items():
        out[getter(s)] = out.get(getter(s), 0.0) + p
    return out


def assert_probs(got: dict, expected: dict):
    assert set(got) == set(expected), f"{sorted(got, key=str)} != {sorted(expected, key=str)}"
    for k, p in expected.items():
        assert got[k] == pytest.approx(float(p), abs=TOL), f"P({k}) = {got[k]}, expected {p}"


def test_preset_start():
    s = PRESET5.initial_state()
    assert s == ConveyorState(belt=(0,) * 5, human=HumanState(pos=0), robot=RobotState(pos="rest"))
    assert s.human.tiredness == 0 and s.human.time_since_rest == 0


# Rule 4: integer values 0, 1, 1, 2, 2, 3 (tsr 5..10), 4 (tsr >= 11) by the count before.
INTEGER_BY_COUNT_BEFORE = [0, 1, 1, 2, 2, 3, 3, 3, 3, 3, 3, 4, 4, 4]


@pytest.mark.parametrize("since", range(len(INTEGER_BY_COUNT_BEFORE)))
def test_integer_tiredness_by_the_count_before_the_step(since):
    # pickup never fails under the preset, so the step is certain; nothing to pick up here
    d = dist(PRESET5, state(hpos=2, since=since), "rest", "pickup")
    (nxt,) = d
    assert nxt.human.tiredness == INTEGER_BY_COUNT_BEFORE[since]
    assert nxt.human.time_since_rest == since + 1


def test_integer_tiredness_pairs_in_states_after_a_step():
    """A state after a step shows (value at tsr - 1, tsr): (2, 5), (3, 6)."""
    for since, pair in [(4, (2, 5)), (5, (3, 6)), (0, (0, 1)), (1, (1, 2))]:
        (nxt,) = dist(PRESET5, state(hpos="drop", since=since), "rest", "putdown")
        assert (nxt.human.tiredness, nxt.human.time_since_rest) == pair


@pytest.mark.parametrize(
    ("values", "count", "expected"),
    [
        ("real", "after", 4 * (1 - math.exp(-0.2 * 4))),
        ("real", "before", 4 * (1 - math.exp(-0.2 * 3))),
        ("integer", "after", 2.0),  # round(2.20)
        ("integer", "before", 2.0),  # round(1.80)
    ],
)
def test_tiredness_fields_combine(values, count, expected):
    config = ConveyorConfig(n=5, tiredness_values=values, tiredness_count=count)
    s = state(hpos=0, rpos=3, since=3, config=config)
    (nxt,) = dist(ConveyorModel(config), s, "rest", "goto_0")
    assert nxt.human.tiredness == pytest.approx(expected, abs=TOL)
    assert nxt.human.time_since_rest == 4


@pytest.mark.parametrize(
    ("since", "before", "after"), [(12, 4, 1), (6, 3, 0), (4, 2, 0), (1, 0, 0)]
)
def test_a_rest_removes_three_and_moves_to_the_rest_location(since, before, after):
    s = state(hpos=3, hbox=True, since=since, rpos=1)
    assert s.human.tiredness == before
    (nxt,) = dist(PRESET5, s, "rest", "rest")  # rest never fails under the preset
    assert nxt.human == HumanState(pos="rest", has_box=True, tiredness=after, time_since_rest=0)
    assert nxt.robot.pos == "rest"  # the robot's rest too; they share it


def test_a_failed_goto_from_the_rest_location_counts_as_resting():
    # at the rest location the human has just rested: a count of 0, tiredness at most 1
    s = state(hpos="rest", tired=1.0, since=0, rpos=4, t=9)
    d = dist(PRESET5, s, "rest", "goto_2")
    stayed = [x for x in d if x.human.pos == "rest"]
    assert len(stayed) == 1
    assert d[stayed[0]] == pytest.approx(0.1, abs=TOL)
    assert stayed[0].human.tiredness == 0 and stayed[0].human.time_since_rest == 0
    for x in d:
        if x.human.pos != "rest":  # it left: no rest, the count before (0) gives 0
            assert (x.human.tiredness, x.human.time_since_rest) == (0, 1)
    assert_probs(
        marginal(d, lambda x: x.human.pos),
        {"rest": 0.1, 2: 0.9 * Fraction(2, 3), 1: 0.9 / 6, 0: 0.9 / 6},
    )


def test_a_failed_goto_from_the_rest_location_does_not_rest_by_the_rest_action():
    model = ConveyorModel(_off_alone("resting", 5))
    d = dist(model, state(hpos="rest", since=6, rpos=4, config=model.config), "rest", "goto_2")
    stayed = [x for x in d if x.human.pos == "rest"]
    assert [(x.human.tiredness, x.human.time_since_rest) for x in stayed] == [(3, 7)]


def test_an_invalid_pickup_or_putdown_at_the_rest_location_counts_as_resting():
    for action in ("pickup", "putdown"):
        s = state(belt=(1, 1, 1, 1, 1), hpos="rest", tired=1.0, since=0, rpos=0, t=14)
        d = dist(PRESET5, s, "rest", action)
        assert [x.human for x in d] == [
            HumanState(pos="rest", has_box=False, tiredness=0, time_since_rest=0)
        ]


def test_a_later_goto_leaves_the_rest_location():
    s = state(hpos="rest", hbox=True, rpos="rest", rbox=True)
    d = dist(PRESET5, s, "goto_drop", "goto_drop")  # no failure at tiredness 0
    # the human takes the drop-off; the robot collides and is sent back to rest
    assert [(x.human.pos, x.robot.pos) for x in d] == [("drop", "rest")]
    d = dist(PRESET5, s, "goto_4", "goto_drop")
    assert marginal(d, lambda x: (x.human.pos, x.robot.pos)) == pytest.approx(
        {("drop", 4): 0.9, ("drop", 3): 0.1}
    )


@pytest.mark.parametrize(("since", "tired"), [(12, 4.0), (4, 2.0)])
def test_pickup_and_rest_never_fail_under_moves_and_putdown(since, tired):
    s = state(belt=(0, 0, 1, 0, 0), hpos=2, since=since, rpos=4)
    assert s.human.tiredness == tired
    (nxt,) = dist(PRESET5, s, "rest", "pickup")
    assert nxt.human.has_box and nxt.belt == (0, 0, 0, 0, 0)
    (nxt,) = dist(PRESET5, s, "rest", "rest")
    assert nxt.human.pos == "rest"
    # under every_action (docs/scenario.md's) the same pickup fails with tiredness / 10
    every = ConveyorModel(_off_alone("human_failures", 5))
    d = dist(every, s, "rest", "pickup")
    assert_probs(marginal(d, lambda x: x.human.has_box), {True: 1 - tired / 10, False: tired / 10})


def test_moves_and_a_valid_putdown_fail_under_moves_and_putdown():
    s = state(hpos="drop", hbox=True, since=12, rpos=1, packed=1)
    assert s.human.tiredness == 4
    d = dist(PRESET5, s, "rest", "putdown")
    assert_probs(marginal(d, lambda x: x.packed), {2: 0.6, 1: 0.4})
    d = dist(PRESET5, state(hpos=1, since=12, rpos=3), "rest", "goto_drop")
    assert_probs(marginal(d, lambda x: x.human.pos), {"drop": 0.6, 1: 0.4})


def test_an_invalid_putdown_never_fails_under_moves_and_putdown():
    """Seen only in the sampler's events: the state is the same either way."""
    rng = np.random.default_rng(7)
    s = state(hpos=2, hbox=True, since=12, rpos=4)
    for _ in range(300):
        _, _, info = PRESET5.step(s, "rest", "putdown", rng)
        assert not info.human_failed
    every = ConveyorModel(_off_alone("human_failures", 5))
    assert any(every.step(s, "rest", "putdown", rng)[2].human_failed for _ in range(300))


@pytest.mark.parametrize(
    ("rpos", "rbox", "action"),
    [(1, False, "pickup"), (2, True, "pickup"), ("drop", False, "putdown"), (3, True, "putdown")],
)
def test_a_robot_invalid_pickup_or_putdown_goes_to_rest(rpos, rbox, action):
    s = state(belt=(0, 0, 1, 0, 0), hpos="drop" if rpos != "drop" else 0, rpos=rpos, rbox=rbox)
    (nxt,) = dist(PRESET5, s, action, "pickup")
    assert nxt.robot == RobotState(pos="rest", has_box=rbox)
    (nxt,) = dist(ConveyorModel(_off_alone("robot_invalid", 5)), s, action, "pickup")
    assert nxt.robot == RobotState(pos=rpos, has_box=rbox)


def test_a_collision_sends_the_robot_to_rest_and_undoes_its_pickup():
    s = state(belt=(0, 0, 1, 0, 0), hpos="drop", rpos=2)
    d = dist(PRESET5, s, "pickup", "goto_2")
    expected = {("rest", False): Fraction(2, 3), (2, True): Fraction(1, 3)}
    assert_probs(marginal(d, lambda x: (x.robot.pos, x.robot.has_box)), expected)
    collided = [x for x in d if x.robot.pos == "rest"]
    assert [x.belt for x in collided] == [(0, 1, 0, 0, 0)]  # the box stays on the belt
    d = dist(ConveyorModel(_off_alone("collision_to", 5)), s, "pickup", "goto_2")
    assert_probs(
        marginal(d, lambda x: x.robot.pos), {"robot_home": Fraction(2, 3), 2: Fraction(1, 3)}
    )


def test_a_collision_at_the_drop_off_undoes_the_putdown():
    s = state(hpos=3, rpos="drop", rbox=True, packed=2, t=4)
    (nxt,) = dist(PRESET5, s, "putdown", "goto_drop")
    assert nxt.robot == RobotState(pos="rest", has_box=True) and nxt.packed == 2


@pytest.mark.parametrize("variant", ["preset", "off:collision_to", "off:robot_invalid"])
def test_a_collision_at_the_rest_location_never_happens(variant):
    model = ConveyorModel(dict(VARIANTS)[variant](5))
    cases = [
        (state(hpos=2, rpos=4), "rest", "rest"),  # both rest: both there
        (state(hpos="rest", rpos=4), "rest", "pickup"),  # human stays, robot joins
        (state(hpos=3, rpos="rest"), "rest", "rest"),  # robot stays, human joins
        (state(hpos=3, rpos="rest"), "goto_drop", "rest"),
    ]
    if variant != "off:robot_invalid":
        cases.append((state(hpos=1, rpos=4), "pickup", "rest"))  # invalid pickup: to rest
    for s, ra, ha in cases:
        d = dist(model, s, ra, ha)
        rows = reference.step_events_ruled(model.config, s, A5[ra], A5[ha], 0)
        assert not any(collision for _, _, collision, *_ in rows)
        rng = np.random.default_rng(3)
        assert not any(model.step(s, ra, ha, rng)[2].collision for _ in range(50))
        if ra != "goto_drop":
            assert all(x.robot.pos == "rest" for x in d)
        assert any(x.human.pos == "rest" for x in d)


def test_both_agents_at_rest():
    s = state(hpos="rest", rpos="rest", tired=1.0, since=0, hbox=True, t=8)
    validate_state(s, PRESET5.config)
    (nxt,) = dist(PRESET5, s, "rest", "rest")
    assert (nxt.human.pos, nxt.robot.pos) == ("rest", "rest")
    assert nxt.human.tiredness == 0 and nxt.human.time_since_rest == 0
    d = dist(PRESET5, state(hpos="rest", rpos="rest"), "goto_0", "goto_0")
    # the human lands on 0; the robot's 0.9 at 0 collides (back to rest), its 0.1 at 1 not
    assert_probs(marginal(d, lambda x: (x.human.pos, x.robot.pos)), {(0, "rest"): 0.9, (0, 1): 0.1})
    for x in d:  # leaving the rest location: a step without rest, count before = 0
        assert (x.human.tiredness, x.human.time_since_rest) == (0, 1)


def test_rest_keeps_the_agent_in_place_by_default_and_with_the_field_off():
    for config in (ConveyorConfig(n=5), _off_alone("rest_location", 5)):
        (nxt,) = dist(ConveyorModel(config), state(hpos=1, rpos=3), "rest", "rest")
        assert (nxt.human.pos, nxt.robot.pos) == (1, 3)


def test_the_default_config_has_no_rest_location():
    with pytest.raises(ValueError, match="human.pos"):
        ConveyorModel(ConveyorConfig(n=5)).transitions(state(hpos="rest", rpos=1), 0, 0)
    with pytest.raises(ValueError, match="robot.pos"):
        ConveyorModel(ConveyorConfig(n=5)).transitions(state(hpos=1, rpos="rest"), 0, 0)
    # the robot alone may be at rest when only a robot rule sends it there
    for field in ("start", "robot_invalid", "collision_to"):
        model = ConveyorModel(_on_alone(field, 5))
        model.transitions(state(hpos=1, rpos="rest"), 0, 0)
        with pytest.raises(ValueError, match="human.pos"):
            model.transitions(state(hpos="rest", rpos=1), 0, 0)


# --- the sampler under the preset ------------------------------------------------------------

SIGNIFICANCE = 1e-4
DRAWS = 30000
SAMPLER_CASES = [
    (state(hpos="rest", tired=1.0, since=0, rpos=1, t=6), "goto_2", "goto_2"),
    (
        state(belt=(1, 0, 1, 1, 0), hpos="drop", hbox=True, since=12, rpos=2),
        "goto_3",
        "putdown",
    ),  # fmt: skip
    (
        state(belt=(0, 1, 1, 0, 1), hpos=4, since=4, rpos="rest", t=7),
        "pickup",
        "goto_1",
    ),  # fmt: skip
]


@pytest.mark.parametrize("case", range(len(SAMPLER_CASES)))
def test_sampler_matches_transitions_chi_square(case):
    s, ra, ha = SAMPLER_CASES[case]
    exact = {x: p for p, x, _ in PRESET5.transitions(s, ra, ha)}
    assert len(exact) > 2
    rng = np.random.default_rng(2000 + case)
    counts = dict.fromkeys(exact, 0)
    for _ in range(DRAWS):
        nxt, _, _ = PRESET5.step(s, ra, ha, rng)
        assert nxt in counts, f"sampled a next state that transitions does not list: {nxt}"
        counts[nxt] += 1
    observed = np.array([counts[x] for x in exact], dtype=float)
    expected = np.array([exact[x] * DRAWS for x in exact])
    assert expected.min() >= 5
    result = chisquare(observed, expected)
    assert result.pvalue > SIGNIFICANCE, (result, observed, expected)


@pytest.mark.parametrize("variant", ["preset", "off:resting", "off:human_failures"])
def test_sampled_steps_and_their_events_are_possible(variant):
    model = ConveyorModel(dict(VARIANTS)[variant](5))

    @settings(max_examples=150, deadline=None)
    @given(data=st.data())
    def run(data):
        s = data.draw(ruled_states(model.config))
        rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
        ra, ha = data.draw(st.integers(0, 8)), data.draw(st.integers(0, 8))
        nxt, r, info = model.step(s, ra, ha, rng)
        possible = [
            (collision, failed, rested)
            for p, x, collision, failed, rested in reference.step_events_ruled(
                model.config, s, ra, ha
            )
            if x == nxt and p > 0
        ]
        assert (info.collision, info.human_failed, info.human_rested) in possible
        assert r == pytest.approx(reference.reward(model.config, nxt), abs=TOL)

    run()


# --- JSON -------------------------------------------------------------------------------------


@settings(max_examples=100, deadline=None)
@given(data=st.data())
def test_states_round_trip_through_json_with_rest(data):
    config = ConveyorConfig.preset("boxpusher", n=data.draw(st.sampled_from(SIZES)))
    s = data.draw(ruled_states(config))
    back = ConveyorState.from_dict(json.loads(json.dumps(s.to_dict())), config)
    assert back == s


def test_json_with_both_agents_at_rest():
    s = state(hpos="rest", rpos="rest")
    text = json.dumps(s.to_dict())
    assert text.count('"pos": "rest"') == 2
    assert ConveyorState.from_dict(json.loads(text), PRESET5.config) == s
    with pytest.raises(ValueError, match="human.pos"):
        ConveyorState.from_dict(json.loads(text), ConveyorConfig(n=5))
    shared_drop = state(hpos="drop", rpos="drop").to_dict()
    with pytest.raises(ValueError, match="never share"):
        ConveyorState.from_dict(shared_drop, PRESET5.config)
