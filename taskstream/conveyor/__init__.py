"""The conveyor-belt scenario (docs/scenario.md): configuration, state, rules, arrivals, picture."""

from .actions import action_index, action_name, action_names
from .arrivals import (
    BOXPUSHER_SEQUENCE,
    PAPER_SEQUENCE,
    ArrivalProcess,
    BernoulliArrivals,
    BurstyArrivals,
    FixedArrivals,
    RecordedArrivals,
    ScheduleArrivals,
    arrivals_text,
    make_arrivals,
    make_planner_arrivals,
)
from .config import ConveyorConfig
from .model import ConveyorModel, StepInfo, TeamStepInfo
from .render import render
from .state import ConveyorState, HumanState, RobotState
from .team_state import TeamState

__all__ = [
    "BOXPUSHER_SEQUENCE",
    "PAPER_SEQUENCE",
    "ArrivalProcess",
    "BernoulliArrivals",
    "BurstyArrivals",
    "ConveyorConfig",
    "ConveyorModel",
    "ConveyorState",
    "FixedArrivals",
    "HumanState",
    "RecordedArrivals",
    "RobotState",
    "ScheduleArrivals",
    "StepInfo",
    "TeamState",
    "TeamStepInfo",
    "action_index",
    "action_name",
    "action_names",
    "arrivals_text",
    "make_arrivals",
    "make_planner_arrivals",
    "render",
]
