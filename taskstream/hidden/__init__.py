"""The hidden human: traits drawn per trial from a prior and kept from the allocator.

`prior.py` is the grid of types, `observation.py` what the robot sees, `belief.py` the
exact filter over the types (docs/hidden-human.md).
"""

from .belief import BeliefFilter, ImpossibleObservationError
from .observation import HIDDEN_COLUMNS, Observation, visible_row
from .prior import Trait, TraitPrior

__all__ = [
    "HIDDEN_COLUMNS",
    "BeliefFilter",
    "ImpossibleObservationError",
    "Observation",
    "Trait",
    "TraitPrior",
    "visible_row",
]
