"""`ConveyorState`: its JSON shape round-trips, its encoding round-trips, and impossible
states are rejected with the offending field named."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from taskstream.conveyor import ConveyorConfig, ConveyorModel, ConveyorState, HumanState, RobotState
from taskstream.conveyor.state import decode, encode, implied_tiredness
from tests.strategies import SIZES, configs, random_play, states


@settings(max_examples=200, deadline=None)
@given(data=st.data())
def test_dict_round_trip(data):
    config = data.draw(configs())
    s = data.draw(states(config, reachable=True))
    assert ConveyorState.from_dict(s.to_dict(), config) == s
    assert ConveyorState.from_dict(json.loads(json.dumps(s.to_dict())), config) == s
    assert ConveyorModel(config).state_from_dict(s.to_dict()) == s


@settings(max_examples=100, deadline=None)
@given(data=st.data())
def test_dict_round_trip_without_a_config(data):
    """Without a config the belt's length sets n and docs/scenario.md's limits apply."""
    config = data.draw(configs(default_rates=True))
    s = data.draw(states(config, reachable=True))
    assert ConveyorState.from_dict(json.loads(json.dumps(s.to_dict()))) == s


@settings(max_examples=200, deadline=None)
@given(data=st.data())
def test_encode_decode_round_trip(data):
    config = data.draw(configs())
    s = data.draw(states(config))
    row = encode(s, config.n)
    assert decode(row, config.n) == s
    model = ConveyorModel(config)
    assert model.decode(model.encode(s)) == s


@settings(max_examples=30, deadline=None)
@given(n=st.sampled_from(SIZES), seed=st.integers(0, 2**32 - 1), steps=st.integers(0, 60))
def test_reachable_states_round_trip(n, seed, steps):
    model = ConveyorModel(ConveyorConfig(n=n))
    s = random_play(model, np.random.default_rng(seed), steps)
    assert ConveyorState.from_dict(json.loads(json.dumps(s.to_dict())), model.config) == s
    assert hash(ConveyorState.from_dict(s.to_dict())) == hash(s)


def test_initial_state_is_spec_start():
    s = ConveyorModel(ConveyorConfig(n=4)).initial_state()
    assert s == ConveyorState(
        belt=(0, 0, 0, 0),
        human=HumanState(pos="human_home", has_box=False, tiredness=0.0, time_since_rest=0),
        robot=RobotState(pos="robot_home", has_box=False),
        packed=0,
        missed=0,
        time_step=0,
    )


def test_states_are_values():
    a = ConveyorState(belt=(1, 0, 0))
    b = ConveyorState.from_dict(a.to_dict())
    assert a == b and hash(a) == hash(b) and len({a, b}) == 1
    with pytest.raises(AttributeError):
        a.packed = 3  # type: ignore[misc]


# --- rejections --------------------------------------------------------------------------

CONFIG = ConveyorConfig(n=5)
GOOD = ConveyorState(
    belt=(1, 0, 1, 0, 0),
    human=HumanState(
        pos=2, has_box=False, tiredness=implied_tiredness(4, CONFIG), time_since_rest=4
    ),
    robot=RobotState(pos="drop", has_box=True),
    packed=3,
    missed=1,
    time_step=9,
).to_dict()


def edited(path: str, value):
    """GOOD with the field at `path` ("human.pos") set to `value` (or deleted: value=...)."""
    data = copy.deepcopy(GOOD)
    *parents, last = path.split(".")
    where = data
    for key in parents:
        where = where[key]
    if value is ...:
        del where[last]
    else:
        where[last] = value
    return data


def test_the_good_state_parses():
    assert ConveyorState.from_dict(GOOD, CONFIG).to_dict() == GOOD


@pytest.mark.parametrize(
    ("path", "value", "named"),
    [
        ("human.pos", "drop", "human.pos and robot.pos"),  # sharing the drop-off
        ("robot.pos", 2, "human.pos and robot.pos"),  # sharing a cell
        ("human.pos", "robot_home", "human.pos"),
        ("robot.pos", "human_home", "robot.pos"),
        ("human.pos", 5, "human.pos"),
        ("human.pos", -1, "human.pos"),
        ("robot.pos", 7, "robot.pos"),
        ("robot.pos", "home", "robot.pos"),
        ("human.pos", 1.0, "human.pos"),
        ("human.pos", True, "human.pos"),
        ("belt", [1, 0, 1, 0], "belt"),
        ("belt", [1, 0, 1, 0, 0, 0], "belt"),
        ("belt", [1, 0, 2, 0, 0], "belt"),
        ("belt", [], "belt"),
        ("belt", "10100", "belt"),
        ("human.tiredness", -0.1, "human.tiredness"),
        ("human.tiredness", 4.01, "human.tiredness"),
        ("human.tiredness", float("nan"), "human.tiredness"),
        ("human.tiredness", float("inf"), "human.tiredness"),
        ("human.tiredness", "1", "human.tiredness"),
        ("human.tiredness", True, "human.tiredness"),
        ("human.time_since_rest", -1, "human.time_since_rest"),
        ("human.time_since_rest", 1.5, "human.time_since_rest"),
        ("human.has_box", 1, "human.has_box"),
        ("robot.has_box", "yes", "robot.has_box"),
        ("packed", -1, "packed"),
        ("missed", 2.0, "missed"),
        ("time_step", -3, "time_step"),
        ("time_step", None, "time_step"),
    ],
)
def test_from_dict_rejects_impossible_values(path, value, named):
    with pytest.raises(ValueError, match="^" + named.replace(".", r"\.")):
        ConveyorState.from_dict(edited(path, value), CONFIG)


@pytest.mark.parametrize(
    ("path", "named"),
    [
        ("colour", "colour"),
        ("human.mood", "mood"),
        ("robot.battery", "battery"),
    ],
)
def test_from_dict_rejects_unknown_keys(path, named):
    data = edited(path, 1)
    with pytest.raises(ValueError, match=named) as err:
        ConveyorState.from_dict(data, CONFIG)
    assert "unknown" in str(err.value)


@pytest.mark.parametrize(
    ("path", "named"),
    [("packed", "packed"), ("human.tiredness", "tiredness"), ("robot.pos", "pos")],
)
def test_from_dict_rejects_missing_keys(path, named):
    with pytest.raises(ValueError, match=named) as err:
        ConveyorState.from_dict(edited(path, ...), CONFIG)
    assert "missing" in str(err.value)


def test_from_dict_rejects_non_objects():
    with pytest.raises(ValueError, match="^human"):
        ConveyorState.from_dict(edited("human", [2, False, 0.0, 0]), CONFIG)
    with pytest.raises(ValueError, match="^state"):
        ConveyorState.from_dict([GOOD], CONFIG)


def test_the_config_sets_the_limits():
    bigger = ConveyorConfig(n=5, max_tiredness=8.0, failure_divisor=10.0)
    data = edited("human.tiredness", implied_tiredness(4, bigger))
    with pytest.raises(ValueError, match="^human.tiredness"):
        ConveyorState.from_dict(data)  # docs/scenario.md's max_tiredness 4
    assert ConveyorState.from_dict(data, bigger)
    with pytest.raises(ValueError, match="^belt"):
        ConveyorState.from_dict(GOOD, ConveyorConfig(n=6))


def test_errors_are_one_line():
    with pytest.raises(ValueError) as err:
        ConveyorState.from_dict(edited("robot.pos", 2), CONFIG)
    assert "\n" not in str(err.value)


def test_the_model_rejects_an_impossible_state_built_by_hand():
    model = ConveyorModel(CONFIG)
    shared = ConveyorState(belt=(0,) * 5, human=HumanState(pos=1), robot=RobotState(pos=1))
    for call in (
        lambda: model.transitions(shared, "rest", "rest"),
        lambda: model.step(shared, "rest", "rest", np.random.default_rng(0)),
        lambda: model.encode(shared),
    ):
        with pytest.raises(ValueError, match="human.pos and robot.pos"):
            call()
    short = ConveyorState(belt=(0,) * 4)
    with pytest.raises(ValueError, match="^belt"):
        model.transitions(short, "rest", "rest")


# --- history: what no trial can reach ------------------------------------------------------


def test_a_tiredness_its_count_does_not_give_is_refused_naming_both_fields():
    with pytest.raises(ValueError) as err:
        ConveyorState.from_dict(edited("human.tiredness", 1.5), CONFIG)
    message = str(err.value)
    assert message.startswith("human.tiredness: got 1.5 with human.time_since_rest 4")
    assert repr(implied_tiredness(4, CONFIG)) in message and "\n" not in message


def test_a_typed_in_tiredness_is_taken_as_the_value_its_count_gives():
    typed = round(implied_tiredness(4, CONFIG), 3)
    state = ConveyorState.from_dict(edited("human.tiredness", typed), CONFIG)
    assert state.human.tiredness == implied_tiredness(4, CONFIG) != typed


def test_after_a_rest_the_tiredness_is_at_most_what_a_rest_leaves():
    rested = edited("human.time_since_rest", 0)
    rested["human"]["tiredness"] = 0.4
    assert ConveyorState.from_dict(rested, CONFIG).human.tiredness == 0.4
    rested["human"]["tiredness"] = 1.2  # max_tiredness 4 - rest_recovery 3 = 1
    with pytest.raises(ValueError, match=r"^human.tiredness: got 1.2 with human.time_since_rest 0"):
        ConveyorState.from_dict(rested, CONFIG)


def test_a_count_longer_than_the_trial_is_refused():
    with pytest.raises(ValueError, match="^human.time_since_rest: got 4 with time_step 3"):
        ConveyorState.from_dict(edited("time_step", 3), CONFIG)


def test_the_authors_integer_tiredness_and_their_rest_location():
    config = ConveyorConfig.preset("boxpusher", n=5)
    data = edited("human.tiredness", 2)  # round(4 (1 - e^-0.6)): the count before the step
    assert ConveyorState.from_dict(data, config).human.tiredness == 2
    with pytest.raises(ValueError, match="^human.tiredness: got 1.5 with"):
        ConveyorState.from_dict(edited("human.tiredness", 1.5), config)
    at_rest = edited("human.pos", "rest")
    at_rest["human"]["tiredness"] = 2
    with pytest.raises(ValueError, match="^human.time_since_rest: got 4 with human.pos 'rest'"):
        ConveyorState.from_dict(at_rest, config)


def test_hand_built_states_for_what_if_questions_need_only_validity():
    model = ConveyorModel(CONFIG)
    odd = ConveyorState(belt=(0,) * 5, human=HumanState(pos=1, tiredness=3.5, time_since_rest=0))
    assert sum(p for p, *_ in model.transitions(odd, "rest", "goto_2")) == pytest.approx(1.0)
