"""Allocators by name: the registered ones, a user's class by import path, bad names and
options as one-line errors."""

from __future__ import annotations

import numpy as np
import pytest

from taskstream import ConveyorConfig, ConveyorModel, make_allocator, register, registered_names
from taskstream.allocators import Allocator, RandomAllocator, allocator_options, registry

MODEL = ConveyorModel(ConveyorConfig(n=4))


class Fixed(Allocator):
    """A user's allocator: always the same joint action."""

    def __init__(self, model, seed=None, *, action: str = "rest"):
        self.action = action
        super().__init__(model, seed)

    def act(self, state):
        return self.action, self.action


def test_the_paper_allocators_are_registered():
    assert {"random", "greedy", "heuristic"} <= set(registered_names())
    assert allocator_options("heuristic") == {
        "target": "next_step_cell",
        "entry_box": False,
        "robot_seeks_box": True,
        "robot_fallback": "random_cell",
        "rest_threshold": 3.0,
    }
    assert allocator_options("random") == {}


def test_random_is_uniform_over_joint_actions():
    allocator = make_allocator("random", MODEL, seed=0)
    assert isinstance(allocator, RandomAllocator)
    seen = {allocator.act(MODEL.initial_state()) for _ in range(2000)}
    assert seen == {(r, h) for r in range(8) for h in range(8)}


def test_import_path_and_register():
    allocator = make_allocator(f"{__name__}:Fixed", MODEL, seed=1, action="goto_2")
    assert allocator.act(MODEL.initial_state()) == ("goto_2", "goto_2")
    register("always_rest", Fixed)
    try:
        assert "always_rest" in registered_names()
        assert make_allocator("always_rest", MODEL).act(MODEL.initial_state()) == ("rest", "rest")
    finally:
        registry._REGISTRY.pop("always_rest")


@pytest.mark.parametrize(
    ("name", "options", "named"),
    [
        ("nope", {}, "nope"),
        ("heuristic", {"depth": 3}, "depth"),
        ("no_such_module_xyz:Thing", {}, "no_such_module_xyz"),
        (f"{__name__}:Missing", {}, "Missing"),
    ],
)
def test_bad_names_and_options(name, options, named):
    with pytest.raises(ValueError, match=named) as err:
        make_allocator(name, MODEL, **options)
    assert "\n" not in str(err.value)


def test_reset_reseeds():
    allocator = make_allocator("random", MODEL, seed=5)
    first = [allocator.act(MODEL.initial_state()) for _ in range(10)]
    allocator.reset(5)
    assert [allocator.act(MODEL.initial_state()) for _ in range(10)] == first
    assert isinstance(allocator.rng, np.random.Generator)
