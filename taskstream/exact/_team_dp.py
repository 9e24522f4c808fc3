"""The compiled passes of a team's exact solve: which states a stage reaches, and the
values of a stage from the next one's (`team.py` drives them).

**A team's state as one number.** A key packs, most significant first, each human's
(location, holds a box, tiredness code), each robot's (location, holds a box), then the
n belt bits, so the arrival is the entry cell's bit n - 1 as in the pair's index. A
tiredness code numbers the (time since rest, tiredness) pairs that human can reach
(`space.build_space` of its own traits). Stages are sorted arrays of keys, looked up
through a hash index (`index_of`): only the reachable states take room.

**Grouping, agent by agent** (`conveyor.outcome_groups`, which says why it is exact):
the step runs once for each combination of the agents' outcome groups, and a joint
action's value is contracted from W[g], the expected reward and next value of
combination g, one agent at a time.

Columns of a value row: (reward, packed) pairs of the optimum (under the planner's model
of arrivals, or the clairvoyant one under a fixed sequence), random, greedy, heuristic,
and a given policy (the model's optimum played on a fixed sequence).
"""

import numpy as np
from numba import njit, prange

from ..allocators.rules.choice import PACKED_RANDOM_CELL, team_rule_action
from ..conveyor import kernel
from ..conveyor.constants import step_constants
from ..conveyor.layout import (
    AT_HAS_BOX,
    AT_POS,
    AT_TIME_SINCE_REST,
    AT_TIREDNESS,
    belt_column,
    human_column,
    robot_column,
)
from ..conveyor.outcome_groups import (
    combination_step,
    contract,
    group_outcomes,
    group_workspace,
    most_groups,
    next_combination,
)
from ._dp import _argmax
from ._hashing import EMPTY, grow, slot

OPTIMAL = 0
RANDOM = 2
GREEDY = 4
HEURISTIC = 6
GIVEN = 8
N_MODEL_COLUMNS = 8  # the planner's model: optimal, random, greedy, heuristic
N_COLUMNS = 10  # a fixed sequence: clairvoyant, random, greedy, heuristic, the given policy
N_OPTIMAL_COLUMNS = 2  # the optimum alone

#: `arrival` of the passes: both arrivals under the planner's model (else a fixed 0/1).
BOTH_ARRIVALS = 2


@njit(cache=True)
def encode_key(s, n, humans, robots, locations, code_start, code_bits, n_codes):
    """The key of team row `s` (packed, missed and the time step left out), or -1 if a
    human's (time since rest, tiredness) is not among its codes."""
    key = np.int64(0)
    for i in range(humans):
        c = human_column(humans, i)
        tsr = s[c + AT_TIME_SINCE_REST]
        if tsr < 0 or tsr + 1 >= code_start.shape[1]:
            return np.int64(-1)
        code = -1
        bits = s[c + AT_TIREDNESS]
        for m in range(code_start[i, tsr], code_start[i, tsr + 1]):
            if code_bits[i, m] == bits:
                code = m
                break
        if code < 0:
            return np.int64(-1)
        key = ((key * locations + s[c + AT_POS]) * 2 + s[c + AT_HAS_BOX]) * n_codes[i] + code
    for j in range(robots):
        c = robot_column(humans, j)
        key = (key * locations + s[c + AT_POS]) * 2 + s[c + AT_HAS_BOX]
    return (key << n) | s[belt_column(humans, robots)]


@njit(cache=True)
def decode_key(key, n, humans, robots, locations, code_tsr, code_bits, n_codes, t, out):
    """Write into the team row `out` the state of `key` at time step t (packed, missed,
    the fractions and the regime 0)."""
    out[:] = 0
    g = belt_column(humans, robots)
    out[g] = key & ((np.int64(1) << n) - 1)
    out[g + 3] = t
    rest = key >> n
    for j in range(robots - 1, -1, -1):
        c = robot_column(humans, j)
        out[c + AT_HAS_BOX] = rest % 2
        rest //= 2
        out[c + AT_POS] = rest % locations
        rest //= locations
    for i in range(humans - 1, -1, -1):
        c = human_column(humans, i)
        code = rest % n_codes[i]
        rest //= n_codes[i]
        out[c + AT_HAS_BOX] = rest % 2
        rest //= 2
        out[c + AT_POS] = rest % locations
        rest //= locations
        out[c + AT_TIREDNESS] = code_bits[i, code]
        out[c + AT_TIME_SINCE_REST] = code_tsr[i, code]


@njit(cache=True)
def workspace(n, agents, row_size):
    """The arrays one pass reuses for every state: `outcome_groups.group_workspace`'s,
    then each combination's successor key and packed, the state and a scratch row."""
    gw = group_workspace(n, agents)
    combos = most_groups(n) ** agents
    return (
        gw[0], gw[1], gw[2], gw[3], gw[4], gw[5], gw[6], gw[7], gw[8],
        np.zeros(combos, dtype=np.int64),  # successor key of each combination
        np.zeros(combos, dtype=np.int64),  # its packed
        np.zeros(row_size, dtype=np.int64),  # the state
        np.zeros(row_size, dtype=np.int64),  # scratch
    )  # fmt: skip


@njit(cache=True)
def expand(key, t, p, locations, code_start, code_tsr, code_bits, n_codes, arrival, x):
    """Decode `key` (stage t) into the workspace's state, group every agent's outcomes and
    write the successor key (with `arrival` 0/1 at the entry cell) and packed of each
    combination of groups, the last agent's group fastest. Returns the combinations."""
    n_groups = x[5]
    succ, packed, s, nxt = x[9:]
    k = step_constants(p)
    n = k.n
    humans = k.humans
    robots = k.robots
    agents = humans + robots
    decode_key(key, n, humans, robots, locations, code_tsr, code_bits, n_codes, t, s)
    g = belt_column(humans, robots)
    total = group_outcomes(s, p, k, x)
    digit = np.zeros(agents, dtype=np.int64)
    for combo in range(total):
        combination_step(s, nxt, digit, arrival, p, x, agents)
        k_next = encode_key(nxt, n, humans, robots, locations, code_start, code_bits, n_codes)
        if k_next < 0:
            raise ValueError("a successor's tiredness is not among its human's codes")
        succ[combo] = k_next
        packed[combo] = nxt[g + 1]
        next_combination(digit, n_groups, agents)
    return total


@njit(cache=True, nogil=True)
def forward(block, t, p, locations, code_start, code_tsr, code_bits, n_codes, arrival, row_size):
    """The keys reachable from the states `block` of stage t under any joint action and
    `arrival` (0/1, or BOTH_ARRIVALS), sorted."""
    k = step_constants(p)
    n = k.n
    entry = np.int64(1) << (n - 1)
    x = workspace(n, k.humans + k.robots, row_size)
    succ = x[9]
    log2_room = 12
    shift = 64 - log2_room
    table = np.full(np.int64(1) << log2_room, EMPTY, dtype=np.int64)
    found = 0
    both = arrival == BOTH_ARRIVALS
    # Under both arrivals the set holds the keys without the arrival (the entry cell is
    # empty after the belt's shift), each standing for itself and itself with a box.
    for b in range(block.shape[0]):
        total = expand(block[b], t, p, locations, code_start, code_tsr, code_bits, n_codes,
                       0 if both else arrival, x)  # fmt: skip
        for combo in range(total):
            kk = succ[combo]
            mask = table.shape[0] - 1
            h = slot(kk, shift)
            while table[h] != EMPTY and table[h] != kk:
                h = (h + 1) & mask
            if table[h] == EMPTY:
                table[h] = kk
                found += 1
                if 2 * found > table.shape[0]:
                    table = grow(table, shift)
                    shift -= 1
    result = np.empty(2 * found if both else found, dtype=np.int64)
    j = 0
    for kk in table:
        if kk != EMPTY:
            result[j] = kk
            j += 1
            if both:
                result[j] = kk | entry
                j += 1
    result.sort()
    return result


@njit(cache=True)
def index_of(keys):
    """A hash table from each of `keys` to its position: (slots, positions), a power of
    two at least twice the keys, open addressing. A lookup costs a probe or two where
    a binary search over a stage of a million keys costs twenty, most of them misses of
    the cache."""
    room = np.int64(1) << max(4, np.int64(np.ceil(np.log2(2 * keys.shape[0] + 1))))
    shift = 64 - np.int64(np.log2(room))
    slots = np.full(room, EMPTY, dtype=np.int64)
    positions = np.zeros(room, dtype=np.int64)
    mask = room - 1
    for j in range(keys.shape[0]):
        h = slot(keys[j], shift)
        while slots[h] != EMPTY:
            h = (h + 1) & mask
        slots[h] = keys[j]
        positions[h] = j
    return slots, positions


@njit(cache=True, inline="always")
def _find(slots, positions, k):
    """The position of `k` in its stage (`index_of`; it must be there)."""
    mask = slots.shape[0] - 1
    shift = 64 - np.int64(np.log2(slots.shape[0]))
    h = slot(k, shift)
    while slots[h] != k:
        if slots[h] == EMPTY:
            raise ValueError("a successor is not in the next stage")
        h = (h + 1) & mask
    return positions[h]


@njit(cache=True, inline="always")
def _next_with(keys, j, k):
    """The position of `k` in the sorted `keys`, at or after j: k is the key at j with the
    entry cell's box, at most 2^(n - 1) keys on (those differing in the lower cells)."""
    while keys[j] != k:
        j += 1
        if j == keys.shape[0] or keys[j] > k:
            raise ValueError("a successor is not in the next stage")
    return j


@njit(cache=True)
def _action_dist(x, agent, a, n, dist):
    """dist[group] = P(group | action a) of one agent; a = PACKED_RANDOM_CELL: the mean
    of the n gotos (a robot the rule sends to a random cell); a < 0: the mean of all."""
    counts, group_of, probs = x[3], x[4], x[2]
    dist[: x[5][agent]] = 0.0
    if a == PACKED_RANDOM_CELL or a < 0:
        pool = n if a == PACKED_RANDOM_CELL else n + 4
        for b in range(pool):
            for c in range(counts[b, agent]):
                dist[group_of[agent, b, c]] += probs[b, agent, c] / pool
    else:
        for c in range(counts[a, agent]):
            dist[group_of[agent, a, c]] += probs[a, agent, c]


@njit(cache=True)
def _expect(w, n_cols, c0, c1, total, x, agents, dist, row):
    """row[c] = sum over combinations g of prod_i dist[i, g_i] w[g, c], c0 <= c < c1."""
    n_groups = x[5]
    for c in range(c0, c1):
        row[c] = 0.0
    digit = np.zeros(agents, dtype=np.int64)
    for combo in range(total):
        pr = 1.0
        for agent in range(agents):
            pr *= dist[agent, digit[agent]]
        if pr != 0.0:
            for c in range(c0, c1):
                row[c] += pr * w[combo * n_cols + c]
        next_combination(digit, n_groups, agents)


@njit(cache=True)
def _dist_of_joint(x, joint, agents, n, dist):
    """Each agent's group distribution under the joint action index `joint`."""
    width = n + 4
    for agent in range(agents - 1, -1, -1):
        _action_dist(x, agent, joint % width, n, dist[agent])
        joint //= width


@njit(cache=True)
def backward(
    block, lo, hi, next_keys, next_slots, next_positions, t, p, locations, code_start, code_tsr,
    code_bits, n_codes, weight, arrival, greedy_rule, heuristic_rule, given, row_size,
    v_next, v_cur, policy,
):  # fmt: skip
    """v_cur[b] for the states block[lo:hi] of stage t from v_next (beside the next
    stage's keys, `index_of` them):
    every column's (expected future reward, packed), `weight` a box delivered at step
    t + 1, `arrival` the fixed 0/1 or BOTH_ARRIVALS (the planner's model). The best joint
    action goes to policy[b]; `given[b]` (if >= 0) is a joint action to evaluate."""
    k = step_constants(p)
    n = k.n
    humans = k.humans
    agents = humans + k.robots
    width = n + 4
    entry = np.int64(1) << (n - 1)
    n_cols = v_next.shape[1]
    x = workspace(n, agents, row_size)
    succ, packed, s = x[9], x[10], x[11]
    combos = succ.shape[0]
    w = np.zeros(combos * n_cols, dtype=np.float64)
    joint = width**agents
    buf_a = np.zeros(max(combos, joint), dtype=np.float64)
    buf_b = np.zeros(max(combos, joint), dtype=np.float64)
    dist = np.zeros((agents, combos), dtype=np.float64)
    start = 0 if arrival == BOTH_ARRIVALS else arrival
    for b in range(lo, hi):
        total = expand(block[b], t, p, locations, code_start, code_tsr, code_bits, n_codes,
                       start, x)  # fmt: skip
        p1 = kernel.arrival_prob_with(s, 1, kernel.ARRIVAL_RANDOM, p, k)
        for combo in range(total):
            d = np.float64(packed[combo])
            base = combo * n_cols
            if arrival == BOTH_ARRIVALS:
                j0 = _find(next_slots, next_positions, succ[combo])
                j1 = _next_with(next_keys, j0, succ[combo] | entry)
                for c in range(0, n_cols, 2):
                    w[base + c] = d * weight + (1.0 - p1) * v_next[j0, c] + p1 * v_next[j1, c]
                    w[base + c + 1] = d + (1.0 - p1) * v_next[j0, c + 1] + p1 * v_next[j1, c + 1]
            else:
                j = _find(next_slots, next_positions, succ[combo])
                for c in range(0, n_cols, 2):
                    w[base + c] = d * weight + v_next[j, c]
                    w[base + c + 1] = d + v_next[j, c + 1]
        row = v_cur[b]
        q = contract(w, n_cols, OPTIMAL, total, x, width, agents, buf_a, buf_b)
        best = _argmax(q[:joint])  # the pair's tie rule: the first within tolerance
        policy[b] = best
        value = q[best]
        _dist_of_joint(x, best, agents, n, dist)
        _expect(w, n_cols, OPTIMAL, OPTIMAL + 2, total, x, agents, dist, row)
        row[OPTIMAL] = value
        if n_cols == 2:
            continue
        for agent in range(agents):
            _action_dist(x, agent, -1, n, dist[agent])
        _expect(w, n_cols, RANDOM, RANDOM + 2, total, x, agents, dist, row)
        for which in range(2):
            c = GREEDY if which == 0 else HEURISTIC
            chosen = team_rule_action(s, p, greedy_rule if which == 0 else heuristic_rule)
            for agent in range(agents):
                _action_dist(x, agent, kernel.agent_value(chosen, agent), n, dist[agent])
            _expect(w, n_cols, c, c + 2, total, x, agents, dist, row)
        if n_cols > GIVEN:
            if given[b] >= 0:
                _dist_of_joint(x, given[b], agents, n, dist)
                _expect(w, n_cols, GIVEN, GIVEN + 2, total, x, agents, dist, row)
            else:
                row[GIVEN] = 0.0
                row[GIVEN + 1] = 0.0


@njit(cache=True, parallel=True)
def backward_parallel(
    block, chunks, next_keys, next_slots, next_positions, t, p, locations, code_start, code_tsr,
    code_bits, n_codes, weight, arrival, greedy_rule, heuristic_rule, given, row_size,
    v_next, v_cur, policy,
):  # fmt: skip
    """`backward` over block, split in `chunks` pieces run on numba's threads."""
    size = block.shape[0]
    for c in prange(chunks):
        backward(
            block, c * size // chunks, (c + 1) * size // chunks, next_keys, next_slots,
            next_positions, t, p, locations,
            code_start, code_tsr, code_bits, n_codes, weight, arrival, greedy_rule,
            heuristic_rule, given, row_size, v_next, v_cur, policy,
        )  # fmt: skip
