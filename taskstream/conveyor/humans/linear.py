"""A toy human, the example of docs/scenarios.md's guide "Adding a model".

Tiredness rises by `rate` in every step without a rest, up to max_tiredness; a rest
removes `recovery` (floored at 0); an action fails with probability tiredness /
failure_divisor. No source: it is the smallest model that is not the paper's. Its
tiredness takes finitely many values over a horizon, so dynamic programming solves it.
"""

from __future__ import annotations

from dataclasses import dataclass

from numba import njit

from .base import HUMANS, check_number, parameter

CODE = 2
_RATE, _RECOVERY = range(2)
#: Entries of the block: the code, then the parameters above.
BLOCK_LENGTH = 3


@HUMANS.register("linear")
@dataclass(frozen=True)
class LinearHuman:
    """Tiredness up by `rate` a working step, down by `recovery` a rest."""

    rate: float = 0.5
    """Tiredness added by a step without rest."""
    recovery: float = 3.0
    """Tiredness removed by a rest."""

    CODE = CODE
    FRACTIONS = False
    FINITE = True
    TABLE_KEYS = ("rate", "recovery")

    def __post_init__(self) -> None:
        check_number("rate", self.rate, 0.0)
        check_number("recovery", self.recovery, 0.0)

    @classmethod
    def from_table(cls, table: dict, **_) -> LinearHuman:
        return cls(**table)

    def block(self) -> tuple[float, ...]:
        return (float(CODE), self.rate, self.recovery)

    def to_spec(self) -> dict:
        return {"model": "linear", "rate": self.rate, "recovery": self.recovery}

    def describe(self) -> str:
        return f"linear(rate {self.rate}, recovery {self.recovery})"


@njit(cache=True, inline="always")
def after(tired, active, fatigued, since_rest_before, resting, p, k):
    if resting:
        return max(0.0, tired - parameter(p, _RECOVERY)), active, fatigued
    return min(k.max_tiredness, tired + parameter(p, _RATE)), active, fatigued


@njit(cache=True, inline="always")
def fail_chance(tired, active, fatigued, p, k):
    return tired / k.failure_divisor
