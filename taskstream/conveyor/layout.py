"""The flat encoding of a state that the compiled kernel works on.

A state is an int64 array of shape [STATE_SIZE]. Positions use the indices of
`actions.location_index`; the belt is a bit mask (bit j set = a box at cell j);
the real-valued fields (tiredness, and the muscle fractions of the three-compartment
human model) are kept exactly as the bit patterns of their float64s so that the whole
state stays one integer row: comparable with `==`, hashable as bytes, storable in a
tree's preallocated [nodes, STATE_SIZE] table.

Columns a scenario part adds go at the end, after TIME_STEP; a part that does not use
them leaves them 0 (so 0.0 as floats), which is also their value at the start.

A team of K humans and M robots (docs/scenario.md, "A team") has one block an agent:
the humans' first four fields human by human, then the robots' two, then the belt,
packed, missed and the time step, then each human's two model fractions, then the
regime. The constants above are that layout for K = M = 1, so a pair's row is what it
always was; the functions below give any team's columns, in compiled code and in Python.
"""

import numpy as np
from numba import njit
from numba.core import types
from numba.extending import intrinsic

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
# The three-compartment human model (humans/three_compartment.py): the active and
# fatigued fractions as float64 bits (the resting fraction is 1 - active - fatigued).
HUMAN_ACTIVE = 10
HUMAN_FATIGUED = 11
# The bursty planner model (arrivals/bursty.py): the regime of the next step, 0 calm, 1 busy.
REGIME = 12
STATE_SIZE = 13

#: Fields of a human's block and of a robot's, from the block's first column.
HUMAN_FIELDS = 4
ROBOT_FIELDS = 2
#: Offsets within a block: position and holds-a-box for both; a human's tiredness (float64
#: bits) and count since rest; then, in the humans' second group, the two model fractions.
AT_POS = 0
AT_HAS_BOX = 1
AT_TIREDNESS = 2
AT_TIME_SINCE_REST = 3
AT_ACTIVE = 0
AT_FATIGUED = 1
FRACTION_FIELDS = 2


@njit(cache=True, inline="always")
def human_column(humans, i):
    """The first column of human i's block (its position)."""
    return HUMAN_FIELDS * i


@njit(cache=True, inline="always")
def robot_column(humans, j):
    """The first column of robot j's block."""
    return HUMAN_FIELDS * humans + ROBOT_FIELDS * j


@njit(cache=True, inline="always")
def agent_column(humans, agent):
    """The first column of agent `agent`'s block, agents in the kernel's order (the
    humans, then the robots)."""
    if agent < humans:
        return human_column(humans, agent)
    return robot_column(humans, agent - humans)


@njit(cache=True, inline="always")
def belt_column(humans, robots):
    """The belt's column; packed, missed and the time step follow it."""
    return HUMAN_FIELDS * humans + ROBOT_FIELDS * robots


@njit(cache=True, inline="always")
def fractions_column(humans, robots, i):
    """The first of human i's two model fractions (active, then fatigued)."""
    return belt_column(humans, robots) + 4 + FRACTION_FIELDS * i


@njit(cache=True, inline="always")
def regime_column(humans, robots):
    return belt_column(humans, robots) + 4 + FRACTION_FIELDS * humans


@njit(cache=True, inline="always")
def state_size(humans, robots):
    """Columns of a team's row (STATE_SIZE for a pair)."""
    return regime_column(humans, robots) + 1


@intrinsic
def _bits_as_float(typingctx, bits):
    """Reinterpret an int64 as the float64 with the same bits (one LLVM bitcast, no copy)."""
    signature = types.float64(types.int64)

    def codegen(context, builder, sig, args):
        return builder.bitcast(args[0], context.get_value_type(types.float64))

    return signature, codegen


@intrinsic
def _float_as_bits(typingctx, value):
    """Reinterpret a float64 as the int64 with the same bits."""
    signature = types.int64(types.float64)

    def codegen(context, builder, sig, args):
        return builder.bitcast(args[0], context.get_value_type(types.int64))

    return signature, codegen


@njit(cache=True, inline="always")
def get_tiredness(s):
    return _bits_as_float(s[HUMAN_TIREDNESS])


@njit(cache=True, inline="always")
def set_tiredness(s, value):
    s[HUMAN_TIREDNESS] = _float_as_bits(np.float64(value))


@njit(cache=True, inline="always")
def get_real(s, column):
    """The float64 kept as bits in `column`."""
    return _bits_as_float(s[column])


@njit(cache=True, inline="always")
def set_real(s, column, value):
    s[column] = _float_as_bits(np.float64(value))


@njit(cache=True, inline="always")
def has_box_at(s, cell):
    return (s[BELT] >> cell) & 1 == 1


@njit(cache=True, inline="always")
def row_equals(table, k, row):
    """Whether state row `k` of `table` [M, STATE_SIZE] equals `row` (a plain loop: no
    temporary array, unlike np.array_equal on a slice)."""
    for i in range(row.shape[0]):  # noqa: SIM110 (numba compiles the loop, not all())
        if table[k, i] != row[i]:
            return False
    return True
