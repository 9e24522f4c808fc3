"""Rewards scored by delivery, the form the searches and the learnt values use.

The trial's return, sum of -step_cost + R packed_t / t, equals -step_cost per step plus
R (1/k + ... + 1/H) for a box delivered at step k. Scored that way a step's reward
depends only on its own deliveries, and the return to go does not depend on `packed`.
"""

import numpy as np
from numba import njit

from ..conveyor.config import P_DELIVERY_REWARD, P_STEP_COST
from ..conveyor.layout import PACKED, TIME_STEP


@njit(cache=True, inline="always")
def harmonic_tail(horizon):
    """tail[k] = 1/k + ... + 1/horizon for k = 1..horizon, tail[horizon + 1] = 0."""
    tail = np.zeros(horizon + 2, dtype=np.float64)
    for k in range(horizon, 0, -1):
        tail[k] = tail[k + 1] + 1.0 / k
    return tail


@njit(cache=True, inline="always")
def delivery_reward(packed_before, after, p, tail):
    """A step's reward scored by delivery (module docstring): -step_cost, plus R times the
    harmonic tail from this step for each box packed in it."""
    packed = after[PACKED] - packed_before
    return -p[P_STEP_COST] + p[P_DELIVERY_REWARD] * packed * tail[after[TIME_STEP]]
