"""The compiled hash set of the sparse passes (the clairvoyant bound's and a team's): keys
are non-negative int64 state indices, EMPTY marks a free slot, open addressing with
Fibonacci hashing (the top `64 - shift` bits of key * 2^64 / golden ratio)."""

import numpy as np
from numba import njit

EMPTY = np.int64(-1)
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)


@njit(cache=True, inline="always")
def slot(key, shift):
    return np.int64((np.uint64(key) * _GOLDEN) >> np.uint64(shift))


@njit(cache=True)
def grow(table, shift):
    """The hash set `table` rehashed into twice the room."""
    bigger = np.full(2 * table.shape[0], EMPTY, dtype=np.int64)
    mask = bigger.shape[0] - 1
    for key in table:
        if key != EMPTY:
            h = slot(key, shift - 1)
            while bigger[h] != EMPTY:
                h = (h + 1) & mask
            bigger[h] = key
    return bigger
