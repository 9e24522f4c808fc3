"""Who the human is: fatigue models, chosen by configuration (`ConveyorConfig.human`).

Each model is one module: a frozen, validated dataclass of its parameters, and its two
compiled functions, the fatigue step (`after`) and the failure chance (`fail_chance`),
which `engine` dispatches on the model's code. docs/scenarios.md ("Human models")
describes each with its source; `population` draws humans per trial.
"""

from __future__ import annotations

import json

# The import order is the registry's: the paper's human first, the toy last.
# isort: off
from .base import HUMANS
from .paper import PaperHuman
from .three_compartment import ThreeCompartmentHuman
from .linear import LinearHuman

# isort: on

HumanModel = PaperHuman | ThreeCompartmentHuman | LinearHuman
MODEL_TYPES = (PaperHuman, ThreeCompartmentHuman, LinearHuman)

_ALLOWED = (
    "None or 'paper' (the paper's human), a model name, or a table with model = "
    + " | ".join(repr(k) for k in HUMANS.names())
)


def make_human(spec) -> HumanModel:
    """The human model `spec` names: None, a name, a table `{model = ..., ...}` (or the
    same as JSON text), or a model, returned as is."""
    if spec is None:
        return PaperHuman()
    if isinstance(spec, MODEL_TYPES):
        return spec
    if isinstance(spec, str):
        if spec.lstrip().startswith("{"):
            try:
                spec = json.loads(spec)
            except json.JSONDecodeError as err:
                raise ValueError(f"human: got {spec!r}: not a JSON table ({err})") from None
        elif spec in HUMANS.names():
            spec = {"model": spec}
    if isinstance(spec, dict):
        return HUMANS.build(spec)
    raise ValueError(f"human: got {spec!r}; allowed: {_ALLOWED}")


__all__ = [
    "HUMANS",
    "MODEL_TYPES",
    "HumanModel",
    "LinearHuman",
    "PaperHuman",
    "ThreeCompartmentHuman",
    "make_human",
]
