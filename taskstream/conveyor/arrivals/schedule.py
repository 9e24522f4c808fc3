"""A schedule: the arrival probability varies with the step (shifts, breaks, ramps).

`p` takes one of three forms:

- a list of one probability a step, step 1 first: `[0.8, 0.8, 0.2, ...]`;
- piecewise, `[[from_step, p], ...]`: p from that step (counted from 1) until the next
  piece; the first piece starts at step 1 and the last one holds for ever;
- an expression in t, the step number from 1 (`expression.StepExpression`):
  `"0.2 if 120 <= t < 150 else 0.8"`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import PROCESSES, is_number
from .expression import StepExpression

#: Steps past the horizon that a planner's table covers for an expression (MCTS looks
#: ahead past the trial's end); beyond them the last value holds.
PLANNER_LOOKAHEAD = 1000

_FORMS = (
    "a list of one probability a step, a list of [from_step, p] pieces starting at step 1, "
    "or an expression in t"
)


@PROCESSES.register("schedule")
@dataclass(frozen=True)
class ScheduleArrivals:
    """A box arrives in step t with probability p(t), drawn from the trial's generator."""

    p: tuple | str
    """A tuple of per-step probabilities, a tuple of (from_step, p) pieces, or an
    expression in t."""

    TABLE_KEYS = ("p",)

    def __post_init__(self) -> None:
        given = p = self.p
        if isinstance(p, list):
            p = tuple(tuple(x) if isinstance(x, list) else x for x in p)
            object.__setattr__(self, "p", p)
        if isinstance(p, str):
            try:
                StepExpression(p)
            except ValueError as err:
                raise ValueError(f"arrivals.p: {err}") from None
        elif isinstance(p, tuple) and p and all(is_number(x) for x in p):
            for t, value in enumerate(p, start=1):
                _check_value(value, t)
        elif isinstance(p, tuple) and p and all(isinstance(x, tuple) for x in p):
            _check_pieces(p)
        else:
            raise ValueError(f"arrivals.p: got {given!r}; allowed: {_FORMS}")

    @classmethod
    def from_table(cls, table: dict, **_) -> ScheduleArrivals:
        if "p" not in table:
            raise ValueError(f"arrivals: the schedule needs p; allowed: {_FORMS}")
        return cls(table["p"])

    @property
    def kind(self) -> str:
        """Which form p has: "steps", "pieces" or "expression"."""
        if isinstance(self.p, str):
            return "expression"
        return "pieces" if isinstance(self.p[0], tuple) else "steps"

    def probabilities(self, steps: int) -> np.ndarray:
        """p(1) .. p(steps) as an array [steps]; a per-step list must be that long."""
        if self.kind == "steps":
            self.check_horizon(steps)
            return np.array(self.p[:steps], dtype=np.float64)
        if self.kind == "pieces":
            out = np.empty(steps, dtype=np.float64)
            for (start, value), nxt in zip(self.p, (*self.p[1:], (steps + 1, None)), strict=True):
                out[start - 1 : min(nxt[0], steps + 1) - 1] = value
            return out
        try:
            values = StepExpression(self.p).values(steps)
        except ValueError as err:
            raise ValueError(f"arrivals.p: {err}") from None
        for t, value in enumerate(values, start=1):
            _check_value(value, t, self.p)
        return np.array(values, dtype=np.float64)

    def draw(self, horizon: int, rng: np.random.Generator, *, trial: int = 0) -> np.ndarray:
        return (rng.random(horizon) < self.probabilities(horizon)).astype(np.int64)

    def check_horizon(self, horizon: int) -> None:
        if self.kind == "steps" and horizon > len(self.p):
            raise ValueError(
                f"arrivals.p: the schedule lists {len(self.p)} steps but the horizon is "
                f"{horizon}; allowed: one probability for each step of the horizon"
            )
        if self.kind == "expression":
            self.probabilities(horizon)

    def describe(self) -> str:
        if self.kind == "expression":
            return f"schedule({self.p})"
        shown = ", ".join(map(str, self.p[:6])) + (", ..." if len(self.p) > 6 else "")
        return f"schedule({self.kind}: {shown})"

    def to_spec(self) -> dict:
        if isinstance(self.p, str):
            return {"process": "schedule", "p": self.p}
        p = [list(x) if isinstance(x, tuple) else x for x in self.p]
        return {"process": "schedule", "p": p}

    def planner_probabilities(self, horizon: int) -> np.ndarray:
        """A per-step list as given, pieces up to the last one's start, an expression
        tabulated to PLANNER_LOOKAHEAD steps past the horizon; the last entry holds after."""
        if self.kind == "steps":
            return np.array(self.p, dtype=np.float64)
        if self.kind == "pieces":
            return self.probabilities(self.p[-1][0])
        return self.probabilities(horizon + PLANNER_LOOKAHEAD)


def _check_value(value, t: int, expression: str | None = None) -> None:
    if not is_number(value) or not 0 <= value <= 1:
        where = f"the expression {expression!r} gives" if expression else "got"
        raise ValueError(
            f"arrivals.p: at step {t} {where} {value!r}; allowed: a probability from 0 to 1"
        )


def _check_pieces(pieces: tuple) -> None:
    previous = 0
    for k, piece in enumerate(pieces):
        ok = len(piece) == 2 and isinstance(piece[0], int) and not isinstance(piece[0], bool)
        if not ok or piece[0] <= previous or (k == 0 and piece[0] != 1):
            raise ValueError(
                f"arrivals.p: piece {k + 1} is {list(piece)!r}; allowed: [from_step, p] pieces, "
                "the first from step 1, the steps increasing"
            )
        _check_value(piece[1], piece[0])
        previous = piece[0]
