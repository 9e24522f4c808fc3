"""The rule-based allocators of the paper, over the compiled rule in `rules`."""

from __future__ import annotations

from ...conveyor import ConveyorModel, ConveyorState
from ..base import Allocator
from .choice import (
    BOXPUSHER_GREEDY,
    BOXPUSHER_HEURISTIC,
    PACKED_RANDOM_CELL,
    RANDOM_CELL,
    SPEC_GREEDY,
    SPEC_HEURISTIC,
    RuleSettings,
    changed_options,
    rule_choice,
    team_rule_action,
)

RULE_OPTION_HELP = {
    "target": "an idle agent goes to a box's 'current_cell' or its 'next_step_cell'",
    "entry_box": "assume a box just beyond the entry, so cell n-1 is always a target "
    "(the authors' code)",
    "robot_seeks_box": "the robot looks for a box cell the human is not sent to before "
    "its fallback (false in the authors' code)",
    "robot_fallback": "where the robot goes with no box cell: 'random_cell' or "
    "'lowest_free_cell' (the authors' goto_0, or goto_1)",
    "rest_threshold": "the human rests at this tiredness or more (none: never)",
}


class RuleAllocator(Allocator):
    """A rule-based allocator (`rules.rule_choice`); its variant is `settings`. For a team,
    each human in turn, then each robot, among the boxes no agent before it was sent to
    (`rules.team_rule_choice`)."""

    OPTION_HELP = RULE_OPTION_HELP
    teams = True

    def __init__(self, model: ConveyorModel, seed: int | None, settings: RuleSettings) -> None:
        self.settings = settings
        self.rule = settings.vector()
        super().__init__(model, seed)

    def act(self, state: ConveyorState) -> tuple[int, ...]:
        model = self.model
        if model.config.has_team_block:
            return self._team_act(state)
        robot, human = rule_choice(model.encode(state), model.params, self.rule)
        if robot == RANDOM_CELL:
            robot = int(self.rng.integers(model.n))
        return int(robot), int(human)

    def _team_act(self, state) -> tuple[int, ...]:
        """The team's actions, robots first; a robot's random cell drawn in robot order."""
        model = self.model
        packed = team_rule_action(model.encode(state), model.params, self.rule)
        return tuple(
            int(self.rng.integers(model.n)) if action == PACKED_RANDOM_CELL else action
            for action in model.agent_actions(packed)
        )


class HeuristicAllocator(RuleAllocator):
    """Algorithm 1 of the paper (docs/scenario.md's reading): rest when tired, chores first,
    then the next-step cell of a box, the human's nearest its lr_bias."""

    name = "heuristic"
    PRESETS = {"boxpusher": changed_options(BOXPUSHER_HEURISTIC, SPEC_HEURISTIC)}

    def __init__(
        self,
        model: ConveyorModel,
        seed: int | None = None,
        *,
        target: str = SPEC_HEURISTIC.target,
        entry_box: bool = SPEC_HEURISTIC.entry_box,
        robot_seeks_box: bool = SPEC_HEURISTIC.robot_seeks_box,
        robot_fallback: str = SPEC_HEURISTIC.robot_fallback,
        rest_threshold: float | None = SPEC_HEURISTIC.rest_threshold,
    ) -> None:
        settings = RuleSettings(target, entry_box, robot_seeks_box, robot_fallback, rest_threshold)
        super().__init__(model, seed, settings)


class GreedyAllocator(RuleAllocator):
    """The paper's greedy policy: the box that leaves soonest, at its current cell; the
    human never rests."""

    name = "greedy"
    PRESETS = {"boxpusher": changed_options(BOXPUSHER_GREEDY, SPEC_GREEDY)}

    def __init__(
        self,
        model: ConveyorModel,
        seed: int | None = None,
        *,
        target: str = SPEC_GREEDY.target,
        entry_box: bool = SPEC_GREEDY.entry_box,
        robot_seeks_box: bool = SPEC_GREEDY.robot_seeks_box,
        robot_fallback: str = SPEC_GREEDY.robot_fallback,
        rest_threshold: float | None = SPEC_GREEDY.rest_threshold,
    ) -> None:
        settings = RuleSettings(target, entry_box, robot_seeks_box, robot_fallback, rest_threshold)
        super().__init__(model, seed, settings)
