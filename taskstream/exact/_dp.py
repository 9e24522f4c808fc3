"""The compiled passes of dynamic programming, one stage per call.

`forward_stage` lists the states reachable one step later; `backward_stage` computes,
for every state of a stage, the values of several policies at once from the next
stage's table: the optimum, random, greedy and heuristic under Bernoulli arrivals,
and the clairvoyant optimum, random, greedy, heuristic and the Bernoulli-optimal
policy under a fixed arrival sequence. One pass shares the costly part, the kernel's
`apply_outcome` for every joint action and outcome, among all of them.

Successors come from the kernel's independent factors (`human_outcomes`,
`robot_outcomes`, both arrivals) combined by `apply_outcome`: the same pieces
`enumerate_transitions` is made of. Deliveries are read as the successor's PACKED
(each stage's states have packed 0).

Many of a state's (human action, human outcome) pairs lead to the same human result:
failing is failing whatever the action, and every goto that lands on cell c lands on
cell c. docs/scenario.md's step order (the human first; the robot's tentative outcome from the
state alone; then collision and belt) makes a successor depend on the human's part
only through that result, and the successor with the robot resting shows the whole
result. So the pairs are grouped by that successor (`_human_effects`) and the robot's
outcomes and the arrivals are combined with one pair of each group: about a third of
the kernel calls. tests/exact checks the grouping against plain enumeration.
"""

import numpy as np
from numba import njit

from ..allocators.rules import RANDOM_CELL, rule_choice
from ..conveyor import kernel
from ..conveyor.config import P_ARRIVAL
from ..conveyor.layout import PACKED, STATE_SIZE, row_equals
from .space import decode_index, state_index

# Columns of a value table row [K]: (expected future reward, expected future packed)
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
    """Per-state work arrays: the human's outcomes and their grouping."""
    width = n + 4
    pairs = width * (n + 1)
    return (
        np.zeros((width, n + 1), dtype=np.int64),  # failed
        np.zeros((width, n + 1), dtype=np.int64),  # dest
        np.zeros((width, n + 1), dtype=np.float64),  # prob
        np.zeros(width, dtype=np.int64),  # counts
        np.zeros((width, n + 1), dtype=np.int64),  # effect_of
        np.zeros(pairs, dtype=np.int64),  # rep_action
        np.zeros(pairs, dtype=np.int64),  # rep_case
        np.zeros((pairs, STATE_SIZE), dtype=np.int64),  # rows
    )


@njit(cache=True)
def forward_stage(block, t, p, r_locs, code_start, code_tsr, code_bits, stamp, out):
    """Indices reachable from the states `block` of stage t, under any joint action and
    either arrival; returned sorted. `stamp` [size] int32 marks what stage t+1 has seen;
    `out` is a buffer of length at least `size` (one stage cannot hold more)."""
    n = np.int64(p[0])
    r_dest, r_prob, r_count = robot_table(n, p)
    failed, dest, prob, h_count, effect_of, rep_action, rep_case, rows = _scratch(n)
    s = np.zeros(STATE_SIZE, dtype=np.int64)
    nxt = np.zeros(STATE_SIZE, dtype=np.int64)
    found = 0
    for b in range(block.shape[0]):
        decode_index(block[b], n, r_locs, code_tsr, code_bits, t, s)
        _human_table(s, n, p, failed, dest, prob, h_count)
        n_effects = _human_effects(
            s, n, p, failed, dest, h_count, effect_of, rep_action, rep_case, rows, nxt
        )
        for e in range(n_effects):
            ha = rep_action[e]
            i = rep_case[e]
            for ra in range(n + 4):
                for j in range(r_count[ra]):
                    for arrived in range(2):
                        kernel.apply_outcome(
                            s, nxt, ra, ha, failed[ha, i] == 1, dest[ha, i],
                            r_dest[ra, j], arrived, p,
                        )  # fmt: skip
                        k = state_index(nxt, n, r_locs, code_start, code_bits)
                        if k < 0:
                            raise ValueError("a successor's tiredness is not in the table")
                        if stamp[k] != t + 1:
                            stamp[k] = t + 1
                            out[found] = k
                            found += 1
    result = out[:found].copy()
    result.sort()
    return result


@njit(cache=True)
def _argmax(values, column):
    """The first action whose value is within TIE_TOLERANCE of the best."""
    best = values[0, column]
    for a in range(1, values.shape[0]):
        if values[a, column] > best:
            best = values[a, column]
    slack = TIE_TOLERANCE * max(1.0, abs(best))
    for a in range(values.shape[0]):
        if values[a, column] >= best - slack:
            return a
    return 0


@njit(cache=True)
def _mean_value(acc, column, out_row):
    """The random policy: every joint action equally likely."""
    v = 0.0
    k = 0.0
    for a in range(acc.shape[0]):
        v += acc[a, column]
        k += acc[a, column + 1]
    out_row[column] = v / acc.shape[0]
    out_row[column + 1] = k / acc.shape[0]


@njit(cache=True)
def _rule_value(acc, column, robot, human, n, out_row):
    """Value and packed of a rule's choice; RANDOM_CELL averages the robot's n gotos."""
    width = n + 4
    if robot == RANDOM_CELL:
        v = 0.0
        k = 0.0
        for cell in range(n):
            v += acc[cell * width + human, column]
            k += acc[cell * width + human, column + 1]
        out_row[column] = v / n
        out_row[column + 1] = k / n
    else:
        out_row[column] = acc[robot * width + human, column]
        out_row[column + 1] = acc[robot * width + human, column + 1]


@njit(cache=True)
def backward_stage(
    block,
    t,
    p,
    r_locs,
    code_start,
    code_tsr,
    code_bits,
    weight,
    fixed_bit,
    greedy_rule,
    heuristic_rule,
    v_next,
    v_cur,
    policy,
    clairvoyant,
):
    """Fill v_cur[idx, :] for the states `block` of stage t from v_next (stage t+1).

    `weight` is the reward of one delivery at step t+1; `fixed_bit` the fixed sequence's
    arrival at step t+1, or -1 to skip the fixed-sequence columns. Writes the
    Bernoulli-optimal joint action (robot * (n+4) + human) of each state into
    `policy` [len(block)] and the clairvoyant one into `clairvoyant`.
    """
    n = np.int64(p[0])
    width = n + 4
    n_joint = width * width
    p_arrive = p[P_ARRIVAL]
    with_fixed = fixed_bit >= 0
    r_dest, r_prob, r_count = robot_table(n, p)
    failed, dest, prob, h_count, effect_of, rep_action, rep_case, rows = _scratch(n)
    s = np.zeros(STATE_SIZE, dtype=np.int64)
    nxt = np.zeros(STATE_SIZE, dtype=np.int64)
    # effect[e, ra, j, :]: the columns' expected (gain + next value) after human group e
    # and robot outcome j of ra, over the arrival.
    effect = np.zeros((width * (n + 1), width, n, N_COLUMNS), dtype=np.float64)
    acc = np.zeros((n_joint, N_COLUMNS), dtype=np.float64)
    for b in range(block.shape[0]):
        idx = block[b]
        decode_index(idx, n, r_locs, code_tsr, code_bits, t, s)
        _human_table(s, n, p, failed, dest, prob, h_count)
        n_effects = _human_effects(
            s, n, p, failed, dest, h_count, effect_of, rep_action, rep_case, rows, nxt
        )
        for e in range(n_effects):
            ha = rep_action[e]
            i = rep_case[e]
            for ra in range(width):
                for j in range(r_count[ra]):
                    cell = effect[e, ra, j]
                    cell[:] = 0.0
                    for arrived in range(2):
                        pb = p_arrive if arrived == 1 else 1.0 - p_arrive
                        pf = 1.0 if with_fixed and arrived == fixed_bit else 0.0
                        if pb <= 0.0 and pf <= 0.0:
                            continue
                        kernel.apply_outcome(
                            s, nxt, ra, ha, failed[ha, i] == 1, dest[ha, i],
                            r_dest[ra, j], arrived, p,
                        )  # fmt: skip
                        k = state_index(nxt, n, r_locs, code_start, code_bits)
                        d = np.float64(nxt[PACKED])
                        gain = d * weight
                        if pb > 0.0:
                            for c in range(0, N_BERNOULLI_COLUMNS, 2):
                                cell[c] += pb * (gain + v_next[k, c])
                                cell[c + 1] += pb * (d + v_next[k, c + 1])
                        if pf > 0.0:
                            for c in range(N_BERNOULLI_COLUMNS, N_COLUMNS, 2):
                                cell[c] += gain + v_next[k, c]
                                cell[c + 1] += d + v_next[k, c + 1]
        n_cols = N_COLUMNS if with_fixed else N_BERNOULLI_COLUMNS
        acc[:, :] = 0.0
        for ha in range(width):
            for i in range(h_count[ha]):
                e = effect_of[ha, i]
                ph = prob[ha, i]
                for ra in range(width):
                    a = ra * width + ha
                    for j in range(r_count[ra]):
                        pp = ph * r_prob[ra, j]
                        cell = effect[e, ra, j]
                        for c in range(n_cols):
                            acc[a, c] += pp * cell[c]
        row = v_cur[idx]
        best = _argmax(acc, B_OPTIMAL)
        policy[b] = best
        row[B_OPTIMAL] = acc[best, B_OPTIMAL]
        row[B_OPTIMAL + 1] = acc[best, B_OPTIMAL + 1]
        _mean_value(acc, B_RANDOM, row)
        g_robot, g_human = rule_choice(s, p, greedy_rule)
        h_robot, h_human = rule_choice(s, p, heuristic_rule)
        _rule_value(acc, B_GREEDY, g_robot, g_human, n, row)
        _rule_value(acc, B_HEURISTIC, h_robot, h_human, n, row)
        if with_fixed:
            best_f = _argmax(acc, F_CLAIRVOYANT)
            clairvoyant[b] = best_f
            row[F_CLAIRVOYANT] = acc[best_f, F_CLAIRVOYANT]
            row[F_CLAIRVOYANT + 1] = acc[best_f, F_CLAIRVOYANT + 1]
            row[F_BERNOULLI_OPTIMAL] = acc[best, F_BERNOULLI_OPTIMAL]
            row[F_BERNOULLI_OPTIMAL + 1] = acc[best, F_BERNOULLI_OPTIMAL + 1]
            _mean_value(acc, F_RANDOM, row)
            _rule_value(acc, F_GREEDY, g_robot, g_human, n, row)
            _rule_value(acc, F_HEURISTIC, h_robot, h_human, n, row)
