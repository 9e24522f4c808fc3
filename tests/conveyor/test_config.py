"""`ConveyorConfig`: the defaults, validation naming the field, the kernel's vector."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from taskstream.conveyor import ConveyorConfig
from taskstream.conveyor import config as config_module


def test_defaults_are_spec_numbers():
    c = ConveyorConfig()
    assert (c.n, c.lr_bias, c.p_arrival, c.horizon) == (5, 0, 0.8, 30)
    assert (c.max_tiredness, c.fatigue_rate, c.rest_recovery, c.failure_divisor) == (4, 0.2, 3, 10)
    assert (c.human_follow_prob, c.robot_accuracy) == (0.5, 0.8)
    assert (c.step_cost, c.delivery_reward) == (1, 10)


def test_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        ConveyorConfig().n = 7  # type: ignore[misc]


BAD = [
    ("n", 0),
    ("n", -2),
    ("n", 2.0),
    ("n", True),
    ("n", "5"),
    ("n", config_module.MAX_BELT_LENGTH + 1),
    ("lr_bias", -1),
    ("lr_bias", 5),  # n = 5: cells 0..4
    ("lr_bias", 1.5),
    ("p_arrival", -0.1),
    ("p_arrival", 1.01),
    ("p_arrival", math.nan),
    ("p_arrival", "0.8"),
    ("horizon", 0),
    ("horizon", 30.0),
    ("max_tiredness", -1.0),
    ("max_tiredness", math.inf),
    ("fatigue_rate", -0.2),
    ("fatigue_rate", math.nan),
    ("rest_recovery", -3.0),
    ("failure_divisor", 3.9),  # below max_tiredness 4: a failure chance above 1
    ("failure_divisor", -10.0),
    ("human_follow_prob", 1.5),
    ("human_follow_prob", -0.5),
    ("robot_accuracy", 1.2),
    ("robot_accuracy", None),
    ("step_cost", math.inf),
    ("step_cost", "1"),
    ("delivery_reward", math.nan),
    ("delivery_reward", False),
]


@pytest.mark.parametrize(("name", "value"), BAD)
def test_bad_values_raise_naming_the_field(name, value):
    with pytest.raises(ValueError, match=f"^{name}: got") as err:
        ConveyorConfig(**{name: value})
    message = str(err.value)
    assert repr(value) in message and "allowed" in message and "\n" not in message


def test_failure_divisor_zero_with_zero_tiredness_is_rejected():
    with pytest.raises(ValueError, match="^failure_divisor"):
        ConveyorConfig(max_tiredness=0.0, failure_divisor=0.0)


@pytest.mark.parametrize(
    "values",
    [
        dict(n=1, lr_bias=0),
        dict(n=config_module.MAX_BELT_LENGTH, lr_bias=61),
        dict(n=9, lr_bias=8, p_arrival=0.0),
        dict(p_arrival=1, human_follow_prob=0, robot_accuracy=1),
        dict(max_tiredness=0.0, fatigue_rate=0.0, rest_recovery=0.0, failure_divisor=1.0),
        dict(max_tiredness=10.0, failure_divisor=10.0),
        dict(n=np.int64(4), lr_bias=np.int64(3)),
        dict(step_cost=-1.0, delivery_reward=-2.0),
    ],
)
def test_good_values_are_accepted(values):
    c = ConveyorConfig(**values)
    for name, value in values.items():
        assert getattr(c, name) == value


def test_dict_round_trip_and_unknown_keys():
    c = ConveyorConfig(n=9, lr_bias=4, p_arrival=0.5)
    assert ConveyorConfig.from_dict(c.to_dict()) == c
    assert ConveyorConfig.from_dict({"n": 3}) == ConveyorConfig(n=3)
    with pytest.raises(ValueError, match="colour") as err:
        ConveyorConfig.from_dict({"n": 3, "colour": "red"})
    assert "allowed" in str(err.value) and "lr_bias" in str(err.value)
    with pytest.raises(ValueError, match="^lr_bias"):
        ConveyorConfig.from_dict({"n": 3, "lr_bias": 3})


def test_params_vector_carries_every_field_but_horizon_and_start():
    c = ConveyorConfig.preset(
        "boxpusher",
        n=7,
        lr_bias=3,
        p_arrival=0.25,
        max_tiredness=5.0,
        fatigue_rate=0.3,
        rest_recovery=2.0,
        failure_divisor=12.0,
        human_follow_prob=0.6,
        robot_accuracy=0.7,
        step_cost=1.5,
        delivery_reward=8.0,
    )
    p = c.params()
    assert p.dtype == np.float64 and p.shape == (config_module.N_PARAMS,)
    m = config_module
    expected = {
        m.P_N: 7,
        m.P_LR_BIAS: 3,
        m.P_ARRIVAL: 0.25,
        m.P_MAX_TIREDNESS: 5.0,
        m.P_FATIGUE_RATE: 0.3,
        m.P_REST_RECOVERY: 2.0,
        m.P_FAILURE_DIVISOR: 12.0,
        m.P_HUMAN_FOLLOW: 0.6,
        m.P_ROBOT_ACCURACY: 0.7,
        m.P_STEP_COST: 1.5,
        m.P_DELIVERY_REWARD: 8.0,
        # Rule codes: the authors' choice is the second of each field's choices.
        m.P_REST_LOCATION: 1,
        m.P_RESTING: 1,
        m.P_TIREDNESS_VALUES: 1,
        m.P_TIREDNESS_COUNT: 1,
        m.P_HUMAN_FAILURES: 1,
        m.P_ROBOT_INVALID: 1,
        m.P_COLLISION_TO: 1,
        m.P_ARRIVAL_STEPS: 0,  # no planner schedule: Bernoulli(p_arrival) every step
    }
    assert len(expected) == config_module.N_PARAMS
    for slot, value in expected.items():
        assert p[slot] == value


def test_every_field_has_help():
    for f in dataclasses.fields(ConveyorConfig):
        assert f.metadata.get("help"), f.name
