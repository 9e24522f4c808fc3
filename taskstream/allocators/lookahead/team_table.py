"""A team's learnt values: the pair's table (`table.py`: flat hash sets a stage, a value
under each of five levels of a state's key, a lookup taking the finest level that holds
one), keyed by any team's row.

A team's key cannot be a mixed-radix number as the pair's is (3 humans and 3 robots at
n = 13 take more than 64 bits at the finest level), so each level's fields are hashed
into 61 bits, the level the last 3. Two states of one stage and level share a key only
if their hashes collide, about once in 10^12 pairs of a million states: then they share
a value, as the states of a coarser level do by design.

The levels are the pair's, agent by agent: 0 every agent's location and box, each
human's time since rest, tiredness and fatigued fraction, the whole belt; 1 each agent's
place (what it can do where it stands, `table._place`), each human's tiredness and
whether it just rested, the first six cells and the boxes beyond; 2 each agent's place,
each human's tiredness in fours, the boxes on the belt and the first cell; 3 each agent's
box and each human's tiredness in fours; 4 the time step alone.
"""

import numpy as np
from numba import njit

from ...conveyor.layout import (
    AT_FATIGUED,
    AT_HAS_BOX,
    AT_POS,
    AT_TIME_SINCE_REST,
    AT_TIREDNESS,
    belt_column,
    fractions_column,
    get_real,
    human_column,
    regime_column,
    robot_column,
)
from .table import LEVELS, _place, _popcount, slot_of


@njit(cache=True, inline="always")
def _mix(h, v):
    """Fold the field `v` into the hash `h` (order matters: fields are never confused)."""
    return (h ^ np.int64(v)) * np.int64(-7046029254386353131) + np.int64(0x632BE59BD9B4E019)


@njit(cache=True)
def team_key(s, k, level):
    """The key of team row `s` at `level` (module docstring); never `table.EMPTY`, and
    keys of different levels never coincide."""
    humans, robots, n = k.humans, k.robots, k.n
    g = belt_column(humans, robots)
    belt = s[g]
    h = _mix(np.int64(level + 1), s[g + 3])
    if level < LEVELS - 1:
        h = _mix(h, s[regime_column(humans, robots)])
        for i in range(humans):
            c = human_column(humans, i)
            pos, box = s[c + AT_POS], s[c + AT_HAS_BOX]
            tired = min(np.int64(get_real(s, c + AT_TIREDNESS) * 4.0 + 0.5), 31)
            since = min(s[c + AT_TIME_SINCE_REST], 15)
            if level <= 1:
                fatigued = get_real(s, fractions_column(humans, robots, i) + AT_FATIGUED)
                h = _mix(h, min(np.int64(fatigued * 16.0), 15))
            if level == 0:
                h = _mix(_mix(_mix(_mix(h, pos), box), since), tired)
            elif level == 1:
                h = _mix(_mix(_mix(h, _place(pos, box, belt, n)), since == 0), tired)
            elif level == 2:
                h = _mix(_mix(h, _place(pos, box, belt, n)), tired // 4)
            else:
                h = _mix(_mix(h, box), tired // 4)
        for j in range(robots):
            c = robot_column(humans, j)
            pos, box = s[c + AT_POS], s[c + AT_HAS_BOX]
            if level == 0:
                h = _mix(_mix(h, pos), box)
            elif level <= 2:
                h = _mix(h, _place(pos, box, belt, n))
            else:
                h = _mix(h, box)
        if level == 0:
            h = _mix(h, belt)
        elif level == 1:
            h = _mix(_mix(h, belt & 63), min(_popcount(belt >> 6), 7))
        elif level == 2:
            h = _mix(_mix(h, min(_popcount(belt), 5)), belt & 1)
    h ^= (h >> 29) & np.int64(0x7FFFFFFFF)
    return (h << 3) | level


@njit(cache=True)
def add_team_stage(keys, values, offsets, t, rows, found, k, backed_up):
    """`table.add_stage` for a team's rows."""
    lo = offsets[t]
    size = offsets[t + 1] - lo
    counts = np.zeros(size, dtype=np.int64)
    for i in range(found):
        for level in range(LEVELS):
            key = team_key(rows[i], k, level)
            slot = slot_of(keys, lo, size, key)
            keys[slot] = key
            values[slot] += backed_up[i]
            counts[slot - lo] += 1
    for j in range(size):
        if counts[j] > 0:
            values[lo + j] /= counts[j]


@njit(cache=True)
def team_learnt_value(keys, values, offsets, s, k, horizon):
    """`table.learnt_value` of a team's row: its finest key's mean (0 at the horizon, or
    past the stages learnt)."""
    t = s[belt_column(k.humans, k.robots) + 3]
    if t >= horizon or t + 1 >= offsets.shape[0]:
        return 0.0
    lo = offsets[t]
    size = offsets[t + 1] - lo
    for level in range(LEVELS):
        key = team_key(s, k, level)
        slot = slot_of(keys, lo, size, key)
        if keys[slot] == key:
            return values[slot]
    return 0.0
