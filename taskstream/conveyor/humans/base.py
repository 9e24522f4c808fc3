"""What every human model shares: the registry of kinds, the parameter block, the checks.

A human model is a frozen dataclass, validated at construction, registered under the
name a table gives as `model` (`human = { model = "three_compartment", ... }`), with

- `CODE`: its number in the parameter vector (the compiled step dispatches on it);
- `FRACTIONS`: whether it keeps the muscle fractions (state columns HUMAN_ACTIVE and
  HUMAN_FATIGUED, `HumanState.active` and `.fatigued`);
- `FINITE`: whether the human's part of the state takes finitely many values over a
  horizon (the time since rest and tiredness pairs), which dynamic programming needs;
- `TABLE_KEYS` and `from_table(table)`: its parameters as TOML keys;
- `block()`: its parameters as floats, the human block of `ConveyorConfig.params()`
  (an empty block for the paper's model, whose parameters are ConveyorConfig fields);
- `to_spec()`: the table `make_human` reads back into an equal model;
- `describe()`: a short name for tables and logs.

Its compiled functions, in its own module, are `after` (the fatigue step) and
`fail_chance` (the probability that an action fails); `engine` dispatches on CODE. Both
take `p`, where the model finds its block, and `k`, the scenario's fields read from `p`
beforehand (`constants.StepConstants`: max_tiredness, failure_divisor and the like).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..parts import PartRegistry
from ..slots import ARRIVAL_BURSTY, BURSTY_TABLE, N_PARAMS, P_ARRIVAL_STEPS

#: Human models by the name a table gives under `model`.
HUMANS = PartRegistry("human", "model")

#: The model code of the paper's human: a parameter vector without a human block.
PAPER_CODE = 0


@njit(cache=True, inline="always")
def human_block(p):
    """Where the human block starts in `p`: after the fixed slots and the planner's
    arrival table. The block is [model code, its parameters...]; none for the paper's."""
    steps = np.int64(p[P_ARRIVAL_STEPS])
    return N_PARAMS + (BURSTY_TABLE if steps == ARRIVAL_BURSTY else steps)


@njit(cache=True, inline="always")
def model_code(p):
    start = human_block(p)
    size = p.shape[0]
    code = p[min(start, size - 1)]  # read before the branch (see kernel.can_fail)
    if start >= size:
        return PAPER_CODE
    return np.int64(code)


@njit(cache=True, inline="always")
def parameter(p, k):
    """The human model's k-th parameter (counted from 0, after its code)."""
    return p[human_block(p) + 1 + k]


def is_number(value) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)


def check_number(
    name: str, value, low: float, high: float | None = None, *, above: bool = False
) -> float:
    """`value` as a float in [low, high] ((low, high] with `above`), or a ValueError
    naming `human.<name>`."""
    ok = is_number(value) and math.isfinite(value)
    ok = ok and (value > low if above else value >= low) and (high is None or value <= high)
    if not ok:
        low_text = f"> {low}" if above else f">= {low}"
        allowed = f"a number {low_text}" + (f" and <= {high}" if high is not None else "")
        raise ValueError(f"human.{name}: got {value!r}; allowed: {allowed}")
    return float(value)
