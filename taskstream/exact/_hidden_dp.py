"""The compiled passes of the hidden human's exact optimum (taskstream/exact/hidden.py).

A *node* is what the robot can know at a stage: the visible state, each live type's
hidden part (its tiredness, a function of the type and of what was seen), and each
type's weight, its prior probability times the likelihood, under that type, of the
human's results seen so far. It is one int64 row, its key:

    [ visible code | tiredness bits of type 0 .. K-1 | weight bits of type 0 .. K-1 ]

a dead type (weight 0) with tiredness 0. The value U of a node is unnormalised: the
expected future reward times the node's total weight, so U(c w) = c U(w) and a child's
weights are its parent's times the child's likelihoods, never divided. Only the
human's result (where it ends, its box, whether it rested) depends on the type; the
robot's outcome and the arrival are common to every type, so their probabilities stay
out of the weights and two paths with the same human results have bit-identical keys
whatever the robot and the belt did. Equal keys are equal subproblems, so a memo on
them is exact; equal beliefs reached by differently ordered products (or proportional
weights) get separate entries: sharing lost, never a wrong value.

Successors come from the kernel's `human_outcomes`, `robot_outcomes` and
`apply_outcome`, grouped as in `_dp`: the human's (action, outcome) pairs by the
visible result (the successor with the robot resting), across types; the robot's
pairs by its tentative outcome. Unlike the MDP, a human group is per human action:
the same result seen after two actions updates the belief differently.
"""

import numpy as np
from numba import njit

from ..conveyor import kernel
from ..conveyor.layout import (
    BELT,
    HUMAN_HAS_BOX,
    HUMAN_POS,
    HUMAN_TIME_SINCE_REST,
    HUMAN_TIREDNESS,
    PACKED,
    ROBOT_HAS_BOX,
    ROBOT_POS,
    STATE_SIZE,
    TIME_STEP,
    get_real,
    row_equals,
    set_real,
)
from ..conveyor.masks import HUMAN, ROBOT, is_useful
from ._dp import _argmax
from ._successors import _robot_effects, robot_table

#: Bits of a location in the visible code (locations 0 .. n + 3).
POS_BITS = 4
#: `expand`'s result when two outcomes of one type look alike but differ in tiredness.
AMBIGUOUS = -1
#: `forward_stage`'s count when the node budget ran out.
OVER_BUDGET = -1


@njit(cache=True, inline="always")
def visible_code(s, n):
    """The visible fields of row `s` packed in one int64 (packed, missed and the step
    are not in it: deliveries are scored as they happen, the step is the stage)."""
    code = s[HUMAN_TIME_SINCE_REST]
    code = (code << POS_BITS) | s[HUMAN_POS]
    code = (code << 1) | s[HUMAN_HAS_BOX]
    code = (code << POS_BITS) | s[ROBOT_POS]
    code = (code << 1) | s[ROBOT_HAS_BOX]
    return (code << n) | s[BELT]


@njit(cache=True)
def decode_visible(code, n, t, out):
    """Write into `out` the row of visible code `code` at step t (hidden part 0)."""
    out[:] = 0
    out[BELT] = code & ((np.int64(1) << n) - 1)
    code >>= n
    out[ROBOT_HAS_BOX] = code & 1
    code >>= 1
    out[ROBOT_POS] = code & ((1 << POS_BITS) - 1)
    code >>= POS_BITS
    out[HUMAN_HAS_BOX] = code & 1
    code >>= 1
    out[HUMAN_POS] = code & ((1 << POS_BITS) - 1)
    code >>= POS_BITS
    out[HUMAN_TIME_SINCE_REST] = code
    out[TIME_STEP] = t


@njit(cache=True, inline="always")
def _hash(key):
    h = np.int64(-3750763034362895579)  # FNV-1a offset, as int64 (wrapping arithmetic)
    for i in range(key.shape[0]):
        x = key[i] * np.int64(-7046029254386353131)  # the golden-ratio multiplier
        h = (h ^ x ^ (x >> 29)) * np.int64(1099511628211)
    return h ^ (h >> 31)


@njit(cache=True)
def find(table, keys, key):
    """The node id of `key` in an open-addressing `table` over `keys`, or -1."""
    mask = table.shape[0] - 1
    i = _hash(key) & mask
    while True:
        node = table[i]
        if node < 0:
            return -1
        if row_equals(keys, node, key):
            return node
        i = (i + 1) & mask


@njit(cache=True)
def _insert(table, key, node):
    """Put node id `node` (whose key is `key`, not yet in `table`) at its first free slot."""
    mask = table.shape[0] - 1
    i = _hash(key) & mask
    while table[i] >= 0:
        i = (i + 1) & mask
    table[i] = node


@njit(cache=True)
def _rehash(keys, count, size):
    table = np.full(size, -1, dtype=np.int64)
    for node in range(count):
        _insert(table, keys[node], node)
    return table


@njit(cache=True)
def _expand(key, t, n, K, params, prune, sc, r_dest, r_count):
    """A node's human groups and robot cases into `sc`: their counts, and the arrival's
    chance (every type's, read from a live one)."""
    n_g = expand_human(key, t, n, K, params, prune, sc)
    if n_g == AMBIGUOUS:
        raise ValueError("a type's tiredness is not determined by what is seen")
    n_f, live = expand_robot(key, t, n, K, params, prune, sc, r_dest, r_count)
    return n_g, n_f, kernel.planner_arrival_p(sc[0][live], params[live])


@njit(cache=True)
def _scratch(n, K):
    width = n + 4
    groups = width * (n + 1)
    r_groups = width * n
    return (
        np.zeros((K, STATE_SIZE), dtype=np.int64),  # rows: each live type's state
        np.zeros(groups, dtype=np.int64),  # g_ha: the human action of group g
        np.zeros(groups, dtype=np.int64),  # g_failed
        np.zeros(groups, dtype=np.int64),  # g_dest
        np.zeros(groups, dtype=np.int64),  # g_rep: a type that produces it
        np.zeros(groups, dtype=np.int64),  # g_code: its visible result
        np.zeros((groups, K), dtype=np.int64),  # g_hidden: each type's tiredness after
        np.zeros((groups, K), dtype=np.float64),  # g_weight: each type's child weight
        np.zeros(width, dtype=np.bool_),  # h_useful
        np.zeros(width, dtype=np.bool_),  # r_useful
        np.zeros(r_groups, dtype=np.bool_),  # f_used
        np.zeros((width, n), dtype=np.int64),  # r_effect_of
        np.zeros(r_groups, dtype=np.int64),  # r_rep_action
        np.zeros(r_groups, dtype=np.int64),  # r_rep_case
        np.zeros(r_groups, dtype=np.int64),  # r_keys
        np.zeros(STATE_SIZE, dtype=np.int64),  # tmp
        np.zeros(n + 1, dtype=np.int64),  # out_failed
        np.zeros(n + 1, dtype=np.int64),  # out_dest
        np.zeros(n + 1, dtype=np.float64),  # out_prob
    )


@njit(cache=True)
def expand_human(key, t, n, K, params, prune, sc):
    """The human groups of node `key` at stage t: returns their count (or AMBIGUOUS) and
    fills g_*: per group its action, a representative outcome, its visible result and
    each type's tiredness after it and child weight (parent weight x likelihood)."""
    (rows, g_ha, g_failed, g_dest, g_rep, g_code, g_hidden, g_weight, h_useful,
     _r_useful, _f_used, _reo, _rra, _rrc, _rk, tmp, out_f, out_d, out_p) = sc  # fmt: skip
    live = -1
    for k in range(K):
        if get_real(key, 1 + K + k) > 0.0:
            decode_visible(key[0], n, t, rows[k])
            rows[k, HUMAN_TIREDNESS] = key[1 + k]
            live = k
    robot_rests = n + 3
    n_g = 0
    for ha in range(n + 4):
        h_useful[ha] = (not prune) or is_useful(rows[live], HUMAN, ha, params[live])
        if not h_useful[ha]:
            continue
        first = n_g
        for k in range(K):
            if get_real(key, 1 + K + k) <= 0.0:
                continue
            count = kernel.human_outcomes(rows[k], ha, params[k], out_f, out_d, out_p)
            for i in range(count):
                kernel.apply_outcome(
                    rows[k], tmp, robot_rests, ha, out_f[i] == 1, out_d[i], 0, 0, params[k]
                )
                code = visible_code(tmp, n)
                g = n_g
                for c in range(first, n_g):
                    if g_code[c] == code:
                        g = c
                        break
                if g == n_g:
                    g_ha[g] = ha
                    g_failed[g] = out_f[i]
                    g_dest[g] = out_d[i]
                    g_rep[g] = k
                    g_code[g] = code
                    g_hidden[g, :] = 0
                    g_weight[g, :] = 0.0
                    n_g += 1
                elif g_weight[g, k] > 0.0 and g_hidden[g, k] != tmp[HUMAN_TIREDNESS]:
                    return AMBIGUOUS
                g_weight[g, k] += out_p[i]
                g_hidden[g, k] = tmp[HUMAN_TIREDNESS]
    for g in range(n_g):
        for k in range(K):
            if g_weight[g, k] > 0.0:
                g_weight[g, k] *= get_real(key, 1 + K + k)
            else:
                g_hidden[g, k] = 0
    return n_g


@njit(cache=True)
def expand_robot(key, t, n, K, params, prune, sc, r_dest, r_count):
    """The robot's groups (`_dp._robot_effects`) and which of them its useful actions
    reach; call after `expand_human` (it reads a live type's row)."""
    rows = sc[0]
    r_useful, f_used, r_effect_of, r_rep_action, r_rep_case, r_keys = sc[9:15]
    live = 0
    for k in range(K):
        if get_real(key, 1 + K + k) > 0.0:
            live = k
    s = rows[live]
    p = params[live]
    n_f = _robot_effects(s, n, p, r_dest, r_count, r_effect_of, r_rep_action, r_rep_case, r_keys)
    f_used[:n_f] = False
    for ra in range(n + 4):
        r_useful[ra] = (not prune) or is_useful(s, ROBOT, ra, p)
        if r_useful[ra]:
            for j in range(r_count[ra]):
                f_used[r_effect_of[ra, j]] = True
    return n_f, live


@njit(cache=True, inline="always")
def child_key(sc, g, K, code, out):
    """The key of group g's child with visible code `code`."""
    g_hidden = sc[6]
    g_weight = sc[7]
    out[0] = code
    for k in range(K):
        out[1 + k] = g_hidden[g, k]
        set_real(out, 1 + K + k, g_weight[g, k])


@njit(cache=True, inline="always")
def child_codes(key, sc, g, f, n, params, r_dest, tmp):
    """(code without arrival, deliveries) of group g's child through robot group f."""
    rows = sc[0]
    g_ha, g_failed, g_dest, g_rep = sc[1], sc[2], sc[3], sc[4]
    r_rep_action, r_rep_case = sc[12], sc[13]
    k = g_rep[g]
    ra = r_rep_action[f]
    kernel.apply_outcome(
        rows[k], tmp, ra, g_ha[g], g_failed[g] == 1, g_dest[g],
        r_dest[ra, r_rep_case[f]], 0, params[k],
    )  # fmt: skip
    return visible_code(tmp, n), tmp[PACKED]


@njit(cache=True)
def forward_stage(keys_t, t, n, K, params, prune, budget):
    """The nodes of stage t + 1 reachable from the nodes `keys_t` of stage t under the
    useful joint actions: (keys, hash table), or an empty key array and the count
    OVER_BUDGET in the table's place when they pass `budget`."""
    width = keys_t.shape[1]
    sc = _scratch(n, K)
    r_dest, _r_prob, r_count = robot_table(n, params[0])
    entry = np.int64(1) << (n - 1)
    cap = 1024
    keys = np.zeros((cap, width), dtype=np.int64)
    table = np.full(2 * cap, -1, dtype=np.int64)
    count = 0
    child = np.zeros(width, dtype=np.int64)
    tmp = np.zeros(STATE_SIZE, dtype=np.int64)
    for b in range(keys_t.shape[0]):
        key = keys_t[b]
        n_g, n_f, p_box = _expand(key, t, n, K, params, prune, sc, r_dest, r_count)
        for g in range(n_g):
            for f in range(n_f):
                if not sc[10][f]:
                    continue
                code, _d = child_codes(key, sc, g, f, n, params, r_dest, tmp)
                for arrived in range(2):
                    if (p_box if arrived == 1 else 1.0 - p_box) <= 0.0:
                        continue
                    child_key(sc, g, K, code | entry if arrived == 1 else code, child)
                    if find(table, keys, child) >= 0:
                        continue
                    if count == cap:
                        grown = np.zeros((2 * cap, width), dtype=np.int64)
                        grown[:cap] = keys
                        keys = grown
                        cap *= 2
                        table = _rehash(keys, count, 2 * cap)
                    keys[count] = child
                    _insert(table, child, count)
                    count += 1
                    if count > budget:
                        return keys[:0], np.full(1, OVER_BUDGET, dtype=np.int64)
    return keys[:count].copy(), table


@njit(cache=True)
def backward_stage(keys_t, t, n, K, params, prune, weight, keys_next, table_next, u_next, last):
    """U and the best joint action (robot * (n + 4) + human) of each node of stage t,
    from stage t + 1's (`last`: t + 1 is the horizon, every U there 0). `weight` is the
    reward of one delivery at step t + 1."""
    width_a = n + 4
    sc = _scratch(n, K)
    r_dest, r_prob, r_count = robot_table(n, params[0])
    entry = np.int64(1) << (n - 1)
    size = keys_t.shape[0]
    u = np.zeros(size, dtype=np.float64)
    policy = np.zeros(size, dtype=np.int16)
    n_groups = width_a * (n + 1)
    x = np.zeros((n_groups, width_a * n), dtype=np.float64)
    q = np.full(width_a * width_a, -np.inf, dtype=np.float64)
    child = np.zeros(keys_t.shape[1], dtype=np.int64)
    tmp = np.zeros(STATE_SIZE, dtype=np.int64)
    for b in range(size):
        key = keys_t[b]
        n_g, n_f, p_box = _expand(key, t, n, K, params, prune, sc, r_dest, r_count)
        g_weight = sc[7]
        for g in range(n_g):
            total = 0.0
            for k in range(K):
                total += g_weight[g, k]
            for f in range(n_f):
                if not sc[10][f]:
                    continue
                code, d = child_codes(key, sc, g, f, n, params, r_dest, tmp)
                acc = total * d * weight
                if not last:
                    for arrived in range(2):
                        p_a = p_box if arrived == 1 else 1.0 - p_box
                        if p_a <= 0.0:
                            continue
                        child_key(sc, g, K, code | entry if arrived == 1 else code, child)
                        node = find(table_next, keys_next, child)
                        if node < 0:
                            raise ValueError("a child is missing from the next stage")
                        acc += p_a * u_next[node]
                x[g, f] = acc
        g_ha = sc[1]
        r_useful = sc[9]
        r_effect_of = sc[11]
        q[:] = -np.inf
        for ra in range(width_a):
            if not r_useful[ra]:
                continue
            for ha in range(width_a):
                if sc[8][ha]:
                    q[ra * width_a + ha] = 0.0
            for g in range(n_g):
                acc = 0.0
                for j in range(r_count[ra]):
                    acc += r_prob[ra, j] * x[g, r_effect_of[ra, j]]
                q[ra * width_a + g_ha[g]] += acc
        best = _argmax(q)
        policy[b] = best
        u[b] = q[best]
    return u, policy


@njit(cache=True)
def next_node(key, t, n, K, params, prune, robot_action, human_action, seen_code, out):
    """Write into `out` the key of the child of node `key` (stage t) that the joint
    action led to and `seen_code` shows; returns False when none does."""
    sc = _scratch(n, K)
    r_dest, _r_prob, r_count = robot_table(n, params[0])
    entry = np.int64(1) << (n - 1)
    tmp = np.zeros(STATE_SIZE, dtype=np.int64)
    n_g = expand_human(key, t, n, K, params, False, sc)
    n_f, _live = expand_robot(key, t, n, K, params, False, sc, r_dest, r_count)
    r_effect_of = sc[11]
    for g in range(n_g):
        if sc[1][g] != human_action:
            continue
        for j in range(r_count[robot_action]):
            f = r_effect_of[robot_action, j]
            code, _d = child_codes(key, sc, g, f, n, params, r_dest, tmp)
            if code == seen_code or (code | entry) == seen_code:
                child_key(sc, g, K, seen_code, out)
                return True
    return False
