"""The flat encoding of a state that the compiled kernel works on.

A state is an int64 array of shape [STATE_SIZE]. Positions use the indices of
`actions.location_index`; the belt is a bit mask (bit j set = a box at cell j);
tiredness, the one real-valued field, is kept exactly as the bit pattern of its
float64 so that the whole state stays one integer row: comparable with `==`,
hashable as bytes, storable in a tree's preallocated [nodes, STATE_SIZE] table.
"""

import numpy as np
from numba import njit

HUMAN_POS = 0
HUMAN_HAS_BOX = 1
HUMAN_TIREDNESS = 2  # float64 bits; read and write through the two helpers below
HUMAN_TIME_SINCE_REST = 3
ROBOT_POS = 4
ROBOT_HAS_BOX = 5
BELT = 6
PACKED = 7
MISSED = 8
TIME_STEP = 9
STATE_SIZE = 10


@njit(cache=True, inline="always")
def get_tiredness(s):
    return s.view(np.float64)[HUMAN_TIREDNESS]


@njit(cache=True, inline="always")
def set_tiredness(s, value):
    s.view(np.float64)[HUMAN_TIREDNESS] = value


@njit(cache=True, inline="always")
def has_box_at(s, cell):
    return (s[BELT] >> cell) & 1 == 1
