"""What an allocator is: anything that maps a state to a joint action.

`act(state) -> (robot_action, human_action)`, actions as names or indices, and
an optional `reset(seed)` called before each trial. `Allocator` is a convenient
base holding the model and a generator seeded by `reset`; subclassing it is not
required.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from ..conveyor import ConveyorModel, ConveyorState

JointAction = tuple[int | str, int | str]


@runtime_checkable
class AllocatorLike(Protocol):
    def act(self, state: ConveyorState) -> JointAction: ...


class Allocator:
    """Base class: `self.model`, and `self.rng`, reseeded by `reset(seed)`."""

    name = "allocator"

    def __init__(self, model: ConveyorModel, seed: int | None = None) -> None:
        self.model = model
        self.reset(seed)

    def reset(self, seed: int | None = None) -> None:
        self.rng = np.random.default_rng(seed)

    def act(self, state: ConveyorState) -> JointAction:
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"{type(self).__name__}(n={self.model.n})"
