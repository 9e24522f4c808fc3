"""The rule-based allocators of the paper, over the compiled rules in `rules`."""

from __future__ import annotations

from ..conveyor import ConveyorModel, ConveyorState
from .base import Allocator
from .rules import RANDOM_CELL, greedy_choice, heuristic_choice


class _RuleAllocator(Allocator):
    def _resolve(self, robot: int, human: int) -> tuple[int, int]:
        if robot == RANDOM_CELL:
            robot = int(self.rng.integers(self.model.n))
        return int(robot), int(human)


class HeuristicAllocator(_RuleAllocator):
    """Algorithm 1 of the paper (SPEC.md's reading): rest when tired, chores first,
    then the next-step cell of a box, the human's nearest its lr_bias."""

    name = "heuristic"
    OPTION_HELP = {"rest_threshold": "the human rests at this tiredness or more"}

    def __init__(
        self, model: ConveyorModel, seed: int | None = None, *, rest_threshold: float = 3.0
    ) -> None:
        if not isinstance(rest_threshold, (int, float)) or isinstance(rest_threshold, bool):
            raise ValueError(f"rest_threshold: got {rest_threshold!r}; allowed: a number")
        self.rest_threshold = float(rest_threshold)
        super().__init__(model, seed)

    def act(self, state: ConveyorState) -> tuple[int, int]:
        s = self.model.encode(state)
        return self._resolve(*heuristic_choice(s, self.model.params, self.rest_threshold))


class GreedyAllocator(_RuleAllocator):
    """The paper's greedy policy: the box that leaves soonest, at its current cell."""

    name = "greedy"

    def act(self, state: ConveyorState) -> tuple[int, int]:
        s = self.model.encode(state)
        return self._resolve(*greedy_choice(s, self.model.params))
