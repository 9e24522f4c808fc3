"""The paper's random policy: a uniformly random joint action."""

from __future__ import annotations

from ...conveyor import ConveyorState
from ..base import Allocator


class RandomAllocator(Allocator):
    """Each agent's action uniform over its n + 4 actions, independently, drawn in the
    joint action's order (robots first, then humans: the pair's robot, then human)."""

    name = "random"
    teams = True
    PRESETS = {"boxpusher": {}}  # the authors' random policy is this one

    def act(self, state: ConveyorState) -> tuple[int, ...]:
        k = self.model.n_actions
        return tuple(int(self.rng.integers(k)) for _ in self.model.agent_names)
