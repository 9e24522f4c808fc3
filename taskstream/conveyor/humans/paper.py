"""The paper's human (docs/scenario.md, "Fatigue"): tiredness from the time since rest.

    tiredness = max_tiredness * (1 - exp(-fatigue_rate * time_since_rest))

after a step without rest; a successful rest removes `rest_recovery` (floored at 0) and
restarts the count; an action fails with probability tiredness / failure_divisor.
Source: the paper's text. The authors' code counts before the step and rounds to an
integer (`tiredness_count = "before"`, `tiredness_values = "integer"`, set by the
preset "boxpusher"): that is this model with those two rule fields, not another model.

Its parameters are ConveyorConfig fields (max_tiredness, fatigue_rate, rest_recovery,
failure_divisor and the two rule fields), so its parameter block is empty and the
default configuration's vector is what it always was.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from numba import njit

from ..slots import (
    P_FATIGUE_RATE,
    P_MAX_TIREDNESS,
    P_TIREDNESS_COUNT,
    P_TIREDNESS_VALUES,
)
from .base import HUMANS, PAPER_CODE


@HUMANS.register("paper")
@dataclass(frozen=True)
class PaperHuman:
    """The paper's fatigue; its parameters are the ConveyorConfig fields named above."""

    CODE = PAPER_CODE
    FRACTIONS = False
    FINITE = True
    TABLE_KEYS = ()

    @classmethod
    def from_table(cls, table: dict, **_) -> PaperHuman:
        return cls()

    def block(self) -> tuple[float, ...]:
        return ()

    def to_spec(self) -> dict:
        return {"model": "paper"}

    def describe(self) -> str:
        return "paper"


@njit(cache=True, inline="always")
def tiredness_after(since_rest_before, p):
    """Tiredness after a step without rest, from the time since rest before the step."""
    counts_after, real_values, most, rate = _tiredness_rules(p)
    return _tiredness(since_rest_before, counts_after, real_values, most, rate)


@njit(cache=True, inline="always")
def _tiredness_rules(p):
    """(counts after the step, real values, max_tiredness, fatigue_rate) from `p`."""
    return (
        p[P_TIREDNESS_COUNT] == 0,
        p[P_TIREDNESS_VALUES] == 0,
        p[P_MAX_TIREDNESS],
        p[P_FATIGUE_RATE],
    )


@njit(cache=True, inline="always")
def _tiredness(since_rest_before, counts_after, real_values, most, rate):
    # The paper's text counts after the step, its code the count before it.
    count = since_rest_before + 1 if counts_after else since_rest_before
    value = most * (1.0 - math.exp(-rate * count))
    if real_values:
        return value  # the paper's text: real
    return float(round(value))  # the paper's code: Python's round, to the nearest integer


@njit(cache=True, inline="always")
def after(tired, active, fatigued, since_rest_before, resting, p, k):
    """(tiredness, active, fatigued) after a step; the fractions are not this model's.
    Its parameters are all scenario fields, read from the step's constants `k`."""
    if resting:
        return max(0.0, tired - k.rest_recovery), active, fatigued
    counts_after = k.tiredness_count == 0
    real_values = k.tiredness_values == 0
    most, rate = k.max_tiredness, k.fatigue_rate
    return _tiredness(since_rest_before, counts_after, real_values, most, rate), active, fatigued


@njit(cache=True, inline="always")
def fail_chance(tired, active, fatigued, p, k):
    """P(an action that can fail does): tiredness / failure_divisor."""
    return tired / k.failure_divisor
