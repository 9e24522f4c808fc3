"""Which successors a state of the exact solves has, and with what chance: the one rule
the four compiled passes (`_dp`'s forward and backward over the dense table,
`clairvoyant`'s over one fixed sequence) share.

`expand` decodes a state, groups both agents' outcomes and writes the successor of each
(human group, robot group) into a `Workspace`; `human_dist`, `robot_dist` and
`joint_values` give a joint action's chance of each group. The passes differ only in
what they do with the successors' keys.

**Grouping.** Many of a state's (human action, human outcome) pairs lead to the same
human result: failing is failing whatever the action, and every goto that lands on
cell c lands on cell c. docs/scenario.md's step order (the human first; the robot's
tentative outcome from the state alone; then collision and belt) makes a successor
depend on the human's part only through that result, and the successor with the robot
resting shows the whole result: the human pairs are grouped by it (`_human_effects`).
Likewise the successor depends on the robot's (action, landing cell) only through its
tentative outcome, `kernel.robot_tentative` (location, pending pickup, pending putdown):
the robot pairs are grouped by it (`_robot_effects`). And the arrival only sets the
entry cell's bit, the lowest bit n - 1 of the index's belt field, after everything
else: `_dp` expands with no arrival and sets the bit itself. So a state costs
|human groups| x |robot groups| kernel calls (about n^2) where every joint action and
outcome would cost about 2 (n+4)^2 (n+1).

The routines a pass calls per state are inlined into it (numba's `inline="always"`):
a call would count each of the workspace's arrays in and out, for every state.
"""

from collections import namedtuple

import numpy as np
from numba import njit

from ..allocators.rules import RANDOM_CELL
from ..conveyor import kernel
from ..conveyor.layout import (
    BELT,
    HUMAN_POS,
    PACKED,
    ROBOT_HAS_BOX,
    ROBOT_POS,
    STATE_SIZE,
    row_equals,
)
from .space import decode_index, state_index

#: One pass's work arrays (`workspace`). The human's tables come in two slots, for a box
#: at the human's cell (1) or not (0) (`_human_part`); W = n + 4 actions, H = W (n + 1)
#: and R = W n the most human and robot groups.
Workspace = namedtuple(
    "Workspace",
    [
        "failed",  # [2, W, n + 1] the human's outcomes: failed 0/1
        "dest",  # [2, W, n + 1] landing cell
        "prob",  # [2, W, n + 1] probability
        "h_count",  # [2, W] outcomes of each action
        "effect_of",  # [2, W, n + 1] the group of each (action, outcome)
        "rep_action",  # [2, H] one (action, outcome) of each group
        "rep_case",  # [2, H]
        "prefix",  # [2, H] the human part of the index of each group's successors
        "slots",  # [4] per slot: the human key it holds, its group count
        "rows",  # [H, STATE_SIZE] each group's result
        "r_dest",  # [W, n] the robot's outcomes (`robot_table`)
        "r_prob",  # [W, n]
        "r_count",  # [W]
        "r_effect_of",  # [W, n] the group of each robot (action, outcome)
        "r_rep_action",  # [R]
        "r_rep_case",  # [R]
        "r_keys",  # [R] each robot group's tentative outcome, as one number
        "s",  # [STATE_SIZE] the state expanded
        "nxt",  # [STATE_SIZE] scratch
        "key",  # [H R] successor of (human group e, robot group f) at e * n_r + f
        "packed",  # [H R] its PACKED
    ],
)


@njit(cache=True)
def _human_table(s, n, p, failed, dest, prob, counts):
    for ha in range(n + 4):
        counts[ha] = kernel.human_outcomes(s, ha, p, failed[ha], dest[ha], prob[ha])


@njit(cache=True)
def _human_effects(s, n, p, failed, dest, counts, effect_of, rep_action, rep_case, rows, scratch):
    """Group the (human action, outcome) pairs of `s` by their result; return the count.

    effect_of[ha, i] is the group of pair (ha, i); rep_action[e], rep_case[e] name one
    pair of group e. The result is read as the successor with the robot resting and no
    arrival, which shows every field the human's part can change.
    """
    robot_rests = n + 3
    n_effects = 0
    for ha in range(n + 4):
        for i in range(counts[ha]):
            kernel.apply_outcome_called(
                s, scratch, robot_rests, ha, failed[ha, i] == 1, dest[ha, i], 0, 0, p
            )
            group = n_effects
            for e in range(n_effects):
                if row_equals(rows, e, scratch):
                    group = e
                    break
            if group == n_effects:
                rows[group, :] = scratch
                rep_action[group] = ha
                rep_case[group] = i
                n_effects += 1
            effect_of[ha, i] = group
    return n_effects


@njit(cache=True)
def _low_index(row, n):
    """The part of a state's index below the human's fields: robot position, box, belt."""
    return ((row[ROBOT_POS] * 2 + row[ROBOT_HAS_BOX]) << n) | row[BELT]


@njit(cache=True)
def _human_part(
    s, idx, n, p, r_locs, code_start, code_bits,
    failed, dest, prob, counts, effect_of, rep_action, rep_case, prefix, slots, rows, scratch,
):  # fmt: skip
    """The human's outcomes and groups in `s` (index `idx`); returns (slot, group count).

    They depend on the state only through the human's fields (position, box, tiredness:
    the index's high part) and whether a box is at the human's cell (pickup's
    precondition): docs/scenario.md's step 1 reads nothing else. So they are kept per
    such key, one slot for each value of the box bit; the states of a sorted stage come
    in long runs of one human part. prefix[slot, e] is the human part of the index of
    group e's successors (the robot changes only its own fields and the belt).
    """
    h_pos = s[HUMAN_POS]
    bit = (s[BELT] >> h_pos) & 1 if h_pos < n else 0
    key = idx >> n
    key //= 2 * r_locs
    if slots[2 * bit] == key:
        return bit, slots[2 * bit + 1]
    _human_table(s, n, p, failed[bit], dest[bit], prob[bit], counts[bit])
    n_h = _human_effects(
        s, n, p, failed[bit], dest[bit], counts[bit], effect_of[bit], rep_action[bit],
        rep_case[bit], rows, scratch,
    )  # fmt: skip
    for e in range(n_h):
        k = state_index(rows[e], n, r_locs, code_start, code_bits)
        if k < 0:
            raise ValueError("a successor's tiredness is not in the table")
        prefix[bit, e] = k - _low_index(rows[e], n)
    slots[2 * bit] = key
    slots[2 * bit + 1] = n_h
    return bit, n_h


@njit(cache=True)
def _robot_effects(s, n, p, r_dest, r_count, r_effect_of, r_rep_action, r_rep_case, keys):
    """Group the robot's (action, outcome) pairs of `s` by its tentative outcome; return
    the count (r_effect_of, r_rep_action, r_rep_case as in `_human_effects`)."""
    n_effects = 0
    for ra in range(n + 4):
        for j in range(r_count[ra]):
            loc, picks, puts = kernel.robot_tentative(s, ra, r_dest[ra, j], p)
            key = loc * 4 + (2 if picks else 0) + (1 if puts else 0)
            group = n_effects
            for f in range(n_effects):
                if keys[f] == key:
                    group = f
                    break
            if group == n_effects:
                keys[group] = key
                r_rep_action[group] = ra
                r_rep_case[group] = j
                n_effects += 1
            r_effect_of[ra, j] = group
    return n_effects


@njit(cache=True)
def robot_table(n, p):
    """Every robot action's outcomes (they do not depend on the state)."""
    dest = np.zeros((n + 4, n), dtype=np.int64)
    prob = np.zeros((n + 4, n), dtype=np.float64)
    counts = np.zeros(n + 4, dtype=np.int64)
    for ra in range(n + 4):
        counts[ra] = kernel.robot_outcomes(ra, p, dest[ra], prob[ra])
    return dest, prob, counts


@njit(cache=True)
def workspace(n, p):
    """A pass's `Workspace`, with the robot's outcomes filled in."""
    width = n + 4
    pairs = width * (n + 1)
    r_pairs = width * n
    r_dest, r_prob, r_count = robot_table(n, p)
    return Workspace(
        np.zeros((2, width, n + 1), dtype=np.int64),
        np.zeros((2, width, n + 1), dtype=np.int64),
        np.zeros((2, width, n + 1), dtype=np.float64),
        np.zeros((2, width), dtype=np.int64),
        np.zeros((2, width, n + 1), dtype=np.int64),
        np.zeros((2, pairs), dtype=np.int64),
        np.zeros((2, pairs), dtype=np.int64),
        np.zeros((2, pairs), dtype=np.int64),
        np.full(4, -1, dtype=np.int64),
        np.zeros((pairs, STATE_SIZE), dtype=np.int64),
        r_dest,
        r_prob,
        r_count,
        np.zeros((width, n), dtype=np.int64),
        np.zeros(r_pairs, dtype=np.int64),
        np.zeros(r_pairs, dtype=np.int64),
        np.zeros(r_pairs, dtype=np.int64),
        np.zeros(STATE_SIZE, dtype=np.int64),
        np.zeros(STATE_SIZE, dtype=np.int64),
        np.zeros(pairs * r_pairs, dtype=np.int64),
        np.zeros(pairs * r_pairs, dtype=np.int64),
    )


@njit(cache=True, inline="always")
def expand(idx, t, p, r_locs, code_start, code_tsr, code_bits, arrival, x):
    """Expand state `idx` of stage t: decode it into x.s, group both agents' outcomes and
    write x.key[e * n_r + f], the index of the successor of human group e and robot
    group f with `arrival` (0/1) at the entry cell, and x.packed[...], its PACKED.
    Returns (slot, n_h, n_r): the human tables' slot in x and the two group counts."""
    n = np.int64(p[0])
    s = x.s
    nxt = x.nxt
    decode_index(idx, n, r_locs, code_tsr, code_bits, t, s)
    slot, n_h = _human_part(
        s, idx, n, p, r_locs, code_start, code_bits, x.failed, x.dest, x.prob, x.h_count,
        x.effect_of, x.rep_action, x.rep_case, x.prefix, x.slots, x.rows, nxt,
    )  # fmt: skip
    n_r = _robot_effects(
        s, n, p, x.r_dest, x.r_count, x.r_effect_of, x.r_rep_action, x.r_rep_case, x.r_keys
    )
    failed = x.failed[slot]
    dest = x.dest[slot]
    rep_action = x.rep_action[slot]
    rep_case = x.rep_case[slot]
    prefix = x.prefix[slot]
    r_dest = x.r_dest
    r_rep_action = x.r_rep_action
    r_rep_case = x.r_rep_case
    key = x.key
    packed = x.packed
    for e in range(n_h):
        ha = rep_action[e]
        i = rep_case[e]
        for f in range(n_r):
            ra = r_rep_action[f]
            kernel.apply_outcome(
                s, nxt, ra, ha, failed[ha, i] == 1, dest[ha, i], r_dest[ra, r_rep_case[f]],
                arrival, p,
            )  # fmt: skip
            key[e * n_r + f] = prefix[e] + _low_index(nxt, n)
            packed[e * n_r + f] = nxt[PACKED]
    return slot, n_h, n_r


@njit(cache=True, inline="always")
def human_dist(x, slot, ha, n_h, out):
    """out[e] = P(human group e | human action ha)."""
    effect_of = x.effect_of[slot, ha]
    prob = x.prob[slot, ha]
    out[:n_h] = 0.0
    for i in range(x.h_count[slot, ha]):
        out[effect_of[i]] += prob[i]


@njit(cache=True, inline="always")
def robot_dist(x, ra, n_r, out):
    """out[f] = P(robot group f | robot action ra); RANDOM_CELL: the mean of the n gotos."""
    r_count = x.r_count
    r_effect_of = x.r_effect_of
    r_prob = x.r_prob
    n = r_count.shape[0] - 4
    out[:n_r] = 0.0
    if ra == RANDOM_CELL:
        for cell in range(n):
            for j in range(r_count[cell]):
                out[r_effect_of[cell, j]] += r_prob[cell, j] / n
    else:
        for j in range(r_count[ra]):
            out[r_effect_of[ra, j]] += r_prob[ra, j]


@njit(cache=True, inline="always")
def joint_values(x, slot, n_h, n_r, w, n_cols, col, col_f, r_val, q, q_f):
    """q[ra * (n + 4) + ha] = sum_e P(e | ha) sum_f P(f | ra) W[e, f, col] for every joint
    action, W[e, f, :] at w[(e * n_r + f) * n_cols:]; q_f the same of column col_f unless
    col_f < 0 (one sweep for both costs little more than one). r_val [2, H]: scratch."""
    both = col_f >= 0
    r_count = x.r_count
    r_effect_of = x.r_effect_of
    r_prob = x.r_prob
    width = r_count.shape[0]
    h_count = x.h_count[slot]
    effect_of = x.effect_of[slot]
    prob = x.prob[slot]
    for ra in range(width):
        for e in range(n_h):
            acc = 0.0
            acc_f = 0.0
            for j in range(r_count[ra]):
                base = (e * n_r + r_effect_of[ra, j]) * n_cols
                acc += r_prob[ra, j] * w[base + col]
                if both:
                    acc_f += r_prob[ra, j] * w[base + col_f]
            r_val[0, e] = acc
            r_val[1, e] = acc_f
        for ha in range(width):
            acc = 0.0
            acc_f = 0.0
            for i in range(h_count[ha]):
                acc += prob[ha, i] * r_val[0, effect_of[ha, i]]
                if both:
                    acc_f += prob[ha, i] * r_val[1, effect_of[ha, i]]
            q[ra * width + ha] = acc
            if both:
                q_f[ra * width + ha] = acc_f
