"""Action and location names and indices (the encoding docs/scenario.md's actions use)."""

from __future__ import annotations

import numpy as np
import pytest

from taskstream.conveyor import (
    ConveyorConfig,
    ConveyorModel,
    action_index,
    action_name,
    action_names,
)
from taskstream.conveyor.actions import location_index, location_name, n_actions


@pytest.mark.parametrize("n", [1, 2, 5, 9, 13])
def test_names_and_indices(n):
    names = action_names(n)
    assert len(names) == n_actions(n) == n + 4
    assert names[:n] == tuple(f"goto_{i}" for i in range(n))
    assert names[n:] == ("pickup", "goto_drop", "putdown", "rest")
    for i, name in enumerate(names):
        assert action_index(name, n) == i
        assert action_index(i, n) == i
        assert action_index(np.int64(i), n) == i
        assert action_name(i, n) == name
        assert action_name(name, n) == name


def test_the_spec_index_formulas():
    n = 5
    assert [action_index(a, n) for a in ("pickup", "goto_drop", "putdown", "rest")] == [5, 6, 7, 8]
    assert action_index("goto_3", n) == 3


@pytest.mark.parametrize(
    "bad", ["goto_5", "goto_-1", "goto_", "goto_x", "Pickup", "jump", "", 9, -1, 2.0, True, None]
)
def test_bad_actions_list_the_valid_ones(bad):
    with pytest.raises(ValueError) as err:
        action_index(bad, 5)
    message = str(err.value)
    assert repr(bad) in message
    for word in ("goto_0", "goto_4", "pickup", "goto_drop", "putdown", "rest", "0 .. 8"):
        assert word in message
    assert "\n" not in message


def test_model_conversions():
    model = ConveyorModel(ConveyorConfig(n=3))
    assert model.action_names == (
        "goto_0",
        "goto_1",
        "goto_2",
        "pickup",
        "goto_drop",
        "putdown",
        "rest",
    )
    assert model.action_index("rest") == 6 and model.action_name(4) == "goto_drop"
    with pytest.raises(ValueError, match="goto_3"):
        model.action_index("goto_3")
    with pytest.raises(ValueError, match="unknown action"):
        model.transitions(model.initial_state(), "fly", "rest")
    with pytest.raises(ValueError, match="unknown action"):
        model.step(model.initial_state(), "rest", 7, np.random.default_rng(0))


@pytest.mark.parametrize("n", [1, 2, 5])
def test_locations(n):
    assert [location_index(j, n) for j in range(n)] == list(range(n))
    assert location_index("drop", n) == n
    assert location_index("human_home", n) == n + 1
    assert location_index("robot_home", n) == n + 2
    for k in range(n + 3):
        assert location_index(location_name(k, n), n) == k
    for bad in (n, -1, "home", 0.0):
        with pytest.raises(ValueError, match="drop"):
            location_index(bad, n)
