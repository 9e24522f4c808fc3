"""The conveyor-belt scenario (docs/scenario.md): configuration, state, rules, arrivals, picture."""

from .actions import action_index, action_name, action_names
from .arrivals import (
    BOXPUSHER_SEQUENCE,
    PAPER_SEQUENCE,
    BernoulliArrivals,
    FixedArrivals,
    make_arrivals,
)
from .config import ConveyorConfig
from .model import ConveyorModel, StepInfo
from .render import render
from .state import ConveyorState, HumanState, RobotState

__all__ = [
    "BOXPUSHER_SEQUENCE",
    "PAPER_SEQUENCE",
    "BernoulliArrivals",
    "ConveyorConfig",
    "ConveyorModel",
    "ConveyorState",
    "FixedArrivals",
    "HumanState",
    "RobotState",
    "StepInfo",
    "action_index",
    "action_name",
    "action_names",
    "make_arrivals",
    "render",
]
