"""Checks of allocator settings shared by the searches: one wording for one rule."""

from __future__ import annotations

import math

import numpy as np


def is_int(value) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


def is_real(value) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)


def check_budget(iterations, time_limit) -> None:
    """A budget per decision: exactly one of an iteration count (>= 1) and seconds (> 0)."""
    if iterations is None and time_limit is None:
        raise ValueError("iterations / time_limit: give one of them (a budget per decision)")
    if iterations is not None and time_limit is not None:
        raise ValueError("iterations / time_limit: give only one of them")
    if iterations is not None and not (is_int(iterations) and iterations >= 1):
        raise ValueError(f"iterations: got {iterations!r}; allowed: an integer >= 1")
    if time_limit is not None and not (is_real(time_limit) and 0 < time_limit < math.inf):
        raise ValueError(f"time_limit: got {time_limit!r}; allowed: seconds > 0")
