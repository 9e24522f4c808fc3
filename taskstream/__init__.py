"""taskstream: task allocation for human-robot collaboration on dynamic task streams."""

from .allocators import Allocator, make_allocator, register, registered_names
from .conveyor import (
    ConveyorConfig,
    ConveyorModel,
    ConveyorState,
    HumanState,
    RobotState,
    TeamState,
    TeamStepInfo,
    make_arrivals,
)
from .episode import TrialRecord, run_episode

__version__ = "0.1.0"

__all__ = [
    "Allocator",
    "ConveyorConfig",
    "ConveyorModel",
    "ConveyorState",
    "HumanState",
    "RobotState",
    "TeamState",
    "TeamStepInfo",
    "TrialRecord",
    "make_allocator",
    "make_arrivals",
    "register",
    "registered_names",
    "run_episode",
]
