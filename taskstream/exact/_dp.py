"""The compiled passes of dynamic programming, one stage per call.

`forward_stage` lists the states reachable one step later; `backward_chunk` computes,
for states of a stage, the values of several policies at once from the next stage's
table: the optimum, random, greedy and heuristic under the planner's model of arrivals
(the "B" columns: Bernoulli(p_arrival), or a schedule whose step-t + 1 entry
`kernel.planner_arrival_p` gives at stage t), and the clairvoyant optimum, random,
greedy, heuristic and the model-optimal policy under a fixed arrival sequence (or, with
`n_cols` = 2, the optimum alone).

Successors come from the kernel's independent factors (`human_outcomes`,
`robot_outcomes`, both arrivals) combined by `apply_outcome`: the same pieces
`enumerate_transitions` is made of. Deliveries are read as the successor's PACKED
(each stage's states have packed 0).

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
else: one `apply_outcome` per (human group, robot group) gives both arrivals' indices.
So a state costs |human groups| x |robot groups| kernel calls (about n^2) where every
joint action and outcome would cost about 2 (n+4)^2 (n+1).

**The values.** With W[e, f] the expected (reward + next value) after human group e
and robot group f (over the arrival), a joint action's value is bilinear:
Q(ra, ha) = sum_e P(e | ha) sum_f P(f | ra) W[e, f]. Only the optimum and the
clairvoyant optimum need Q of every joint action (one column each); every other
column is read at one action (a rule's choice, the argmax) or at the mean of all
actions (random: the product of the two agents' mean outcome distributions).
tests/exact checks all of it against a plain expectimax.
"""

import numpy as np
from numba import njit, prange

from ..allocators.rules import RANDOM_CELL, rule_choice
from ..conveyor import kernel
from ..conveyor.layout import (
    BELT,
    HUMAN_POS,
    PACKED,
    ROBOT_HAS_BOX,
    ROBOT_POS,
    STATE_SIZE,
    TIME_STEP,
    row_equals,
)
from .space import decode_index, state_index

# Columns of a value table row: (expected future reward, expected future packed)
# pairs. Rewards are delivery rewards only (the -step_cost * H is added outside).
B_OPTIMAL = 0  # Bernoulli arrivals: the optimal policy
B_RANDOM = 2
B_GREEDY = 4
B_HEURISTIC = 6
F_CLAIRVOYANT = 8  # the fixed sequence: the clairvoyant optimum
F_RANDOM = 10
F_GREEDY = 12
F_HEURISTIC = 14
F_BERNOULLI_OPTIMAL = 16  # the Bernoulli-optimal policy played on the fixed sequence
N_COLUMNS = 18
N_BERNOULLI_COLUMNS = 8
N_OPTIMAL_COLUMNS = 2  # V* alone

#: Two actions' values closer than this (relative) count as a tie: the lower index wins.
TIE_TOLERANCE = 1e-12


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
            kernel.apply_outcome(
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
def _scratch(n):
    """Work arrays: both agents' outcomes and their grouping. The human's come in two
    slots (`_HumanCache`): for a box at the human's cell (1) or not (0)."""
    width = n + 4
    pairs = width * (n + 1)
    return (
        np.zeros((2, width, n + 1), dtype=np.int64),  # failed
        np.zeros((2, width, n + 1), dtype=np.int64),  # dest
        np.zeros((2, width, n + 1), dtype=np.float64),  # prob
        np.zeros((2, width), dtype=np.int64),  # counts
        np.zeros((2, width, n + 1), dtype=np.int64),  # effect_of
        np.zeros((2, pairs), dtype=np.int64),  # rep_action
        np.zeros((2, pairs), dtype=np.int64),  # rep_case
        np.zeros((2, pairs), dtype=np.int64),  # prefix: the successor index's human part
        np.full(4, -1, dtype=np.int64),  # per slot: the human key it holds, its group count
        np.zeros((pairs, STATE_SIZE), dtype=np.int64),  # rows
        np.zeros((width, n), dtype=np.int64),  # r_effect_of
        np.zeros(width * n, dtype=np.int64),  # r_rep_action
        np.zeros(width * n, dtype=np.int64),  # r_rep_case
        np.zeros(width * n, dtype=np.int64),  # keys
    )


@njit(cache=True)
def forward_stage(block, t, p, r_locs, code_start, code_tsr, code_bits, stamp, out):
    """Indices reachable from the states `block` of stage t, under any joint action and
    either arrival; returned sorted. `stamp` [size] int32 marks what stage t+1 has seen;
    `out` is a buffer of length at least `size` (one stage cannot hold more)."""
    n = np.int64(p[0])
    entry = np.int64(1) << (n - 1)
    r_dest, r_prob, r_count = robot_table(n, p)
    (failed_, dest_, prob_, h_count_, effect_of_, rep_action_, rep_case_, prefix_, slots,
     rows, r_effect_of, r_rep_action, r_rep_case, keys) = _scratch(n)  # fmt: skip
    s = np.zeros(STATE_SIZE, dtype=np.int64)
    nxt = np.zeros(STATE_SIZE, dtype=np.int64)
    found = 0
    for b in range(block.shape[0]):
        idx = block[b]
        decode_index(idx, n, r_locs, code_tsr, code_bits, t, s)
        slot, n_h = _human_part(
            s, idx, n, p, r_locs, code_start, code_bits, failed_, dest_, prob_, h_count_,
            effect_of_, rep_action_, rep_case_, prefix_, slots, rows, nxt,
        )  # fmt: skip
        failed = failed_[slot]
        dest = dest_[slot]
        rep_action = rep_action_[slot]
        rep_case = rep_case_[slot]
        prefix = prefix_[slot]
        n_r = _robot_effects(s, n, p, r_dest, r_count, r_effect_of, r_rep_action, r_rep_case, keys)
        for e in range(n_h):
            ha = rep_action[e]
            i = rep_case[e]
            for f in range(n_r):
                ra = r_rep_action[f]
                kernel.apply_outcome(
                    s, nxt, ra, ha, failed[ha, i] == 1, dest[ha, i],
                    r_dest[ra, r_rep_case[f]], 0, p,
                )  # fmt: skip
                k = prefix[e] + _low_index(nxt, n)
                if k & entry:
                    raise ValueError("the entry cell is occupied before the arrival")
                for kk in (k, k | entry):
                    if stamp[kk] != t + 1:
                        stamp[kk] = t + 1
                        out[found] = kk
                        found += 1
    result = out[:found].copy()
    result.sort()
    return result


@njit(cache=True)
def _argmax(q):
    """The first action whose value is within TIE_TOLERANCE of the best."""
    best = q[0]
    for a in range(1, q.shape[0]):
        if q[a] > best:
            best = q[a]
    slack = TIE_TOLERANCE * max(1.0, abs(best))
    for a in range(q.shape[0]):
        if q[a] >= best - slack:
            return a
    return 0


@njit(cache=True)
def _human_dist(ha, h_count, effect_of, prob, n_h, out):
    """out[e] = P(human group e | human action ha)."""
    out[:n_h] = 0.0
    for i in range(h_count[ha]):
        out[effect_of[ha, i]] += prob[ha, i]


@njit(cache=True)
def _robot_dist(ra, n, r_count, r_effect_of, r_prob, n_r, out):
    """out[f] = P(robot group f | robot action ra); RANDOM_CELL: the mean of the n gotos."""
    out[:n_r] = 0.0
    if ra == RANDOM_CELL:
        for cell in range(n):
            for j in range(r_count[cell]):
                out[r_effect_of[cell, j]] += r_prob[cell, j] / n
    else:
        for j in range(r_count[ra]):
            out[r_effect_of[ra, j]] += r_prob[ra, j]


@njit(cache=True)
def _expect(w, n_r, n_cols, hv, rv, n_h, c0, c1, row):
    """row[c] = sum_e hv[e] sum_f rv[f] W[e, f, c] for c0 <= c < c1."""
    for c in range(c0, c1):
        row[c] = 0.0
    for e in range(n_h):
        he = hv[e]
        if he == 0.0:
            continue
        for f in range(n_r):
            pr = he * rv[f]
            if pr == 0.0:
                continue
            base = (e * n_r + f) * n_cols
            for c in range(c0, c1):
                row[c] += pr * w[base + c]


@njit(cache=True)
def backward_chunk(
    block, lo, hi, t, p, r_locs, code_start, code_tsr, code_bits, weight, fixed_bit,
    greedy_rule, heuristic_rule, v_next, v_cur, policy, clairvoyant,
):  # fmt: skip
    """Fill v_cur[idx, :] for the states block[lo:hi] of stage t from v_next (stage t+1).

    The tables' width says which columns: N_COLUMNS, N_BERNOULLI_COLUMNS or
    N_OPTIMAL_COLUMNS. `weight` is the reward of one delivery at step t+1; `fixed_bit`
    the fixed sequence's arrival at step t+1 (used with N_COLUMNS only). Writes the
    Bernoulli-optimal joint action (robot * (n+4) + human) of each state into
    `policy` [len(block)] and the clairvoyant one into `clairvoyant`.
    """
    n = np.int64(p[0])
    width = n + 4
    n_joint = width * width
    entry = np.int64(1) << (n - 1)
    n_cols = v_next.shape[1]
    with_fixed = n_cols == N_COLUMNS
    with_rules = n_cols >= N_BERNOULLI_COLUMNS
    r_dest, r_prob, r_count = robot_table(n, p)
    (failed_, dest_, prob_, h_count_, effect_of_, rep_action_, rep_case_, prefix_, slots,
     rows, r_effect_of, r_rep_action, r_rep_case, keys) = _scratch(n)  # fmt: skip
    s = np.zeros(STATE_SIZE, dtype=np.int64)
    s[TIME_STEP] = t
    pb1 = kernel.planner_arrival_p(s, p)  # the step's p: a schedule's entry, or p_arrival
    pb0 = 1.0 - pb1
    nxt = np.zeros(STATE_SIZE, dtype=np.int64)
    max_h = width * (n + 1)
    max_r = width * n
    w = np.zeros(max_h * max_r * n_cols, dtype=np.float64)
    q = np.zeros(n_joint, dtype=np.float64)
    q_f = np.zeros(n_joint, dtype=np.float64)
    r_val = np.zeros(max_h, dtype=np.float64)
    r_val_f = np.zeros(max_h, dtype=np.float64)
    hv = np.zeros(max_h, dtype=np.float64)
    rv = np.zeros(max_r, dtype=np.float64)
    for b in range(lo, hi):
        idx = block[b]
        decode_index(idx, n, r_locs, code_tsr, code_bits, t, s)
        slot, n_h = _human_part(
            s, idx, n, p, r_locs, code_start, code_bits, failed_, dest_, prob_, h_count_,
            effect_of_, rep_action_, rep_case_, prefix_, slots, rows, nxt,
        )  # fmt: skip
        failed = failed_[slot]
        dest = dest_[slot]
        prob = prob_[slot]
        h_count = h_count_[slot]
        effect_of = effect_of_[slot]
        rep_action = rep_action_[slot]
        rep_case = rep_case_[slot]
        prefix = prefix_[slot]
        n_r = _robot_effects(s, n, p, r_dest, r_count, r_effect_of, r_rep_action, r_rep_case, keys)
        # W[e, f, :]: expected (gain + next value) over the arrival.
        for e in range(n_h):
            ha = rep_action[e]
            i = rep_case[e]
            for f in range(n_r):
                ra = r_rep_action[f]
                kernel.apply_outcome(
                    s, nxt, ra, ha, failed[ha, i] == 1, dest[ha, i],
                    r_dest[ra, r_rep_case[f]], 0, p,
                )  # fmt: skip
                k0 = prefix[e] + _low_index(nxt, n)
                k1 = k0 | entry
                d = np.float64(nxt[PACKED])
                gain = d * weight
                base = (e * n_r + f) * n_cols
                for c in range(0, min(n_cols, N_BERNOULLI_COLUMNS), 2):
                    w[base + c] = gain + pb0 * v_next[k0, c] + pb1 * v_next[k1, c]
                    w[base + c + 1] = d + pb0 * v_next[k0, c + 1] + pb1 * v_next[k1, c + 1]
                if with_fixed:
                    kf = k1 if fixed_bit == 1 else k0
                    for c in range(N_BERNOULLI_COLUMNS, N_COLUMNS, 2):
                        w[base + c] = gain + v_next[kf, c]
                        w[base + c + 1] = d + v_next[kf, c + 1]
        # Q of every joint action, for the optimum (and the clairvoyant optimum).
        for ra in range(width):
            for e in range(n_h):
                acc = 0.0
                acc_f = 0.0
                for j in range(r_count[ra]):
                    base = (e * n_r + r_effect_of[ra, j]) * n_cols
                    acc += r_prob[ra, j] * w[base + B_OPTIMAL]
                    if with_fixed:
                        acc_f += r_prob[ra, j] * w[base + F_CLAIRVOYANT]
                r_val[e] = acc
                r_val_f[e] = acc_f
            for ha in range(width):
                acc = 0.0
                acc_f = 0.0
                for i in range(h_count[ha]):
                    acc += prob[ha, i] * r_val[effect_of[ha, i]]
                    acc_f += prob[ha, i] * r_val_f[effect_of[ha, i]]
                q[ra * width + ha] = acc
                q_f[ra * width + ha] = acc_f
        row = v_cur[idx]
        best = _argmax(q)
        policy[b] = best
        _human_dist(best % width, h_count, effect_of, prob, n_h, hv)
        _robot_dist(best // width, n, r_count, r_effect_of, r_prob, n_r, rv)
        _expect(w, n_r, n_cols, hv, rv, n_h, B_OPTIMAL, B_OPTIMAL + 2, row)
        row[B_OPTIMAL] = q[best]
        if with_fixed:
            _expect(w, n_r, n_cols, hv, rv, n_h, F_BERNOULLI_OPTIMAL, N_COLUMNS, row)
            best_f = _argmax(q_f)
            clairvoyant[b] = best_f
            _human_dist(best_f % width, h_count, effect_of, prob, n_h, hv)
            _robot_dist(best_f // width, n, r_count, r_effect_of, r_prob, n_r, rv)
            _expect(w, n_r, n_cols, hv, rv, n_h, F_CLAIRVOYANT, F_CLAIRVOYANT + 2, row)
            row[F_CLAIRVOYANT] = q_f[best_f]
        if not with_rules:
            continue
        # Random: both agents' outcome distributions averaged over their actions.
        hv[:n_h] = 0.0
        for ha in range(width):
            for i in range(h_count[ha]):
                hv[effect_of[ha, i]] += prob[ha, i] / width
        rv[:n_r] = 0.0
        for ra in range(width):
            for j in range(r_count[ra]):
                rv[r_effect_of[ra, j]] += r_prob[ra, j] / width
        _expect(w, n_r, n_cols, hv, rv, n_h, B_RANDOM, B_RANDOM + 2, row)
        if with_fixed:
            _expect(w, n_r, n_cols, hv, rv, n_h, F_RANDOM, F_RANDOM + 2, row)
        for which in range(2):
            robot, human = rule_choice(s, p, greedy_rule if which == 0 else heuristic_rule)
            _human_dist(human, h_count, effect_of, prob, n_h, hv)
            _robot_dist(robot, n, r_count, r_effect_of, r_prob, n_r, rv)
            c = B_GREEDY if which == 0 else B_HEURISTIC
            _expect(w, n_r, n_cols, hv, rv, n_h, c, c + 2, row)
            if with_fixed:
                c = F_GREEDY if which == 0 else F_HEURISTIC
                _expect(w, n_r, n_cols, hv, rv, n_h, c, c + 2, row)


@njit(cache=True, parallel=True)
def backward_stage_parallel(
    block, chunks, t, p, r_locs, code_start, code_tsr, code_bits, weight, fixed_bit,
    greedy_rule, heuristic_rule, v_next, v_cur, policy, clairvoyant,
):  # fmt: skip
    """`backward_chunk` over block, split in `chunks` pieces run on numba's threads."""
    size = block.shape[0]
    for c in prange(chunks):
        lo = c * size // chunks
        hi = (c + 1) * size // chunks
        backward_chunk(
            block, lo, hi, t, p, r_locs, code_start, code_tsr, code_bits, weight, fixed_bit,
            greedy_rule, heuristic_rule, v_next, v_cur, policy, clairvoyant,
        )  # fmt: skip
