"""A three-compartment muscle-fatigue human (Xia and Frey-Law 2008, with the rest factor
of the 3CC-r variant, Looft, Herkert and Frey-Law 2018).

The human's working capacity is split into fractions that sum to 1: active MA (muscle
producing the load), resting MR (available) and fatigued MF (unavailable until it
recovers). A controller C(t) moves resting capacity into activity to meet the target
load TL, and back when the load falls:

    dMA/dt = C - F MA        dMR/dt = -C + R' MF        dMF/dt = F MA - R' MF

    C = L (TL - MA)   if MA < TL and MR > TL - MA   (enough rested capacity)
    C = L MR          if MA < TL and MR <= TL - MA  (all of it, not enough)
    C = L (TL - MA)   if MA >= TL                   (release the excess)

with R' = R in a working step and r R during a rest (3CC-r: rest recovers faster).

Read into the conveyor: a step lasts `step_seconds`; a step in which the human rests
(successfully, `kernel.is_resting`) is a rest at TL = 0, every other step (a failed
action included) a work step at TL = `work_load`. The ODE is integrated by forward
Euler in ceil(step_seconds / substep_seconds) equal sub-steps. The fatigued fraction
sets the chance of failure: the human's tiredness is max_tiredness * MF, so an action
fails with probability max_tiredness * MF / failure_divisor (0.4 MF by default), and the
rule-based allocators that rest at a tiredness read it on the paper's scale.

The fractions depend on the whole history of rests, so this human's state is not
finite: dynamic programming refuses it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from numba import njit

from .base import HUMANS, check_number, parameter

CODE = 1
# The block's parameters, after the code.
_F, _R, _REST_FACTOR, _LOAD, _STEP_SECONDS, _SUBSTEPS, _GAIN = range(7)
#: Entries of the block: the code, then the parameters above.
BLOCK_LENGTH = 8


@HUMANS.register("three_compartment")
@dataclass(frozen=True)
class ThreeCompartmentHuman:
    """Muscle fractions active / resting / fatigued, stepped once a decision."""

    fatigue: float = 0.0146
    """F, per second: the flow from active to fatigued."""
    recovery: float = 0.0022
    """R, per second: the flow from fatigued to resting."""
    rest_factor: float = 7.5
    """r: R is multiplied by it in a rest step (1 gives the original 3CC model)."""
    work_load: float = 0.3
    """TL of a work step, a fraction of the maximum (0 < TL <= 1); a rest has TL = 0."""
    step_seconds: float = 5.0
    """How long one decision step lasts, in seconds."""
    gain: float = 10.0
    """L, per second: the controller's gain (L_D = L_R)."""
    substep_seconds: float = 0.05
    """The longest Euler sub-step, in seconds."""

    CODE = CODE
    FRACTIONS = True
    FINITE = False
    TABLE_KEYS = (
        "fatigue",
        "recovery",
        "rest_factor",
        "work_load",
        "step_seconds",
        "gain",
        "substep_seconds",
    )

    def __post_init__(self) -> None:
        check_number("fatigue", self.fatigue, 0.0)
        check_number("recovery", self.recovery, 0.0)
        check_number("rest_factor", self.rest_factor, 0.0)
        check_number("work_load", self.work_load, 0.0, 1.0, above=True)
        check_number("step_seconds", self.step_seconds, 0.0, above=True)
        check_number("gain", self.gain, 0.0, above=True)
        check_number("substep_seconds", self.substep_seconds, 0.0, above=True)
        fastest = max(self.gain + self.fatigue, self.rest_factor * self.recovery, self.recovery)
        if self.substep_seconds * fastest > 1.0:
            raise ValueError(
                f"human.substep_seconds: got {self.substep_seconds!r}; allowed: at most "
                f"{1.0 / fastest:.6g} s (1 / the fastest rate, so that every Euler sub-step "
                "keeps the fractions in [0, 1])"
            )

    @classmethod
    def from_table(cls, table: dict, **_) -> ThreeCompartmentHuman:
        return cls(**table)

    @property
    def substeps(self) -> int:
        """Euler sub-steps a decision step."""
        return max(1, math.ceil(self.step_seconds / self.substep_seconds - 1e-9))

    def block(self) -> tuple[float, ...]:
        return (
            float(CODE),
            self.fatigue,
            self.recovery,
            self.rest_factor,
            self.work_load,
            self.step_seconds,
            float(self.substeps),
            self.gain,
        )

    def to_spec(self) -> dict:
        return {"model": "three_compartment", **{k: getattr(self, k) for k in self.TABLE_KEYS}}

    def describe(self) -> str:
        return (
            f"three_compartment(F {self.fatigue}, R {self.recovery}, r {self.rest_factor}, "
            f"load {self.work_load}, {self.step_seconds} s a step)"
        )


@njit(cache=True, inline="always")
def after(tired, active, fatigued, since_rest_before, resting, p, k):
    """(tiredness, active, fatigued) after one step: `resting` at TL = 0 with r R, else
    working at TL = work_load with R; forward Euler in the block's sub-steps."""
    f = parameter(p, _F)
    load = 0.0 if resting else parameter(p, _LOAD)
    rec = parameter(p, _R) * (parameter(p, _REST_FACTOR) if resting else 1.0)
    gain = parameter(p, _GAIN)
    substeps = int(parameter(p, _SUBSTEPS))
    dt = parameter(p, _STEP_SECONDS) / substeps
    ma = active
    mf = fatigued
    for _ in range(substeps):
        mr = 1.0 - ma - mf
        # The controller: all the rested capacity when it falls short, else the gap.
        c = gain * mr if ma < load and mr <= load - ma else gain * (load - ma)
        d_ma = c - f * ma
        d_mf = f * ma - rec * mf
        ma += dt * d_ma
        mf += dt * d_mf
    return k.max_tiredness * mf, ma, mf


@njit(cache=True, inline="always")
def fail_chance(tired, active, fatigued, p, k):
    """max_tiredness * MF / failure_divisor (tiredness is max_tiredness * MF)."""
    return tired / k.failure_divisor
