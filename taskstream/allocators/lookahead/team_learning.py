"""A team's learning: `learning.py`'s rounds of sampling and fitting, on a team's rows.

Sampling follows the team rule (each robot's random cell drawn) or, after the first
round, the learnt values' own choice (`team_backup`); each agent's action is replaced by
a uniformly drawn useful one with the chance `explore`. Fitting backs each sampled state
up with `team_backup`, stage by stage from the last, on Numba's threads.
"""

import numpy as np
from numba import njit, prange

from ...conveyor import kernel
from ...conveyor.constants import step_constants
from ...conveyor.layout import AT_HAS_BOX, AT_POS, agent_column, belt_column
from ...conveyor.masks import useful_at
from ..rules.choice import PACKED_RANDOM_CELL, team_rule_action
from .table import EMPTY, power_of_two, slot_of
from .team_backup import CHOICE_IN_TURN, team_backup, team_work
from .team_table import add_team_stage, team_key


@njit(cache=True, inline="always")
def _uniform_useful(s, k, agent, rng):
    """One of `agent`'s useful actions in `s`, uniformly."""
    c = agent_column(k.humans, agent)
    pos, box, belt = s[c + AT_POS], s[c + AT_HAS_BOX], s[belt_column(k.humans, k.robots)]
    count = 0
    for a in range(k.n + 4):
        if useful_at(pos, box, belt, a, k.n, k):
            count += 1
    pick = rng.integers(0, count)
    for a in range(k.n + 4):
        if useful_at(pos, box, belt, a, k.n, k):
            if pick == 0:
                return a
            pick -= 1
    return k.n + 3


@njit(cache=True)
def _behaviour(s, p, k, rule, explore, rng, table, horizon, tail, choice, rounds, gx, tw):
    """The behaviour policy's packed joint action (module docstring)."""
    keys, values, offsets = table
    agents = k.humans + k.robots
    if keys.shape[0] > 1:
        packed = team_backup(s, p, horizon, tail, keys, values, offsets, rule, choice, rounds,
                             gx, tw)[1]  # fmt: skip
    else:
        packed = team_rule_action(s, p, rule)
        for a in range(k.humans, agents):
            if kernel.agent_value(packed, a) == PACKED_RANDOM_CELL:
                shift = kernel.AGENT_BITS * a
                packed = (packed & ~(PACKED_RANDOM_CELL << shift)) | (rng.integers(0, k.n) << shift)
    for agent in range(agents):
        if rng.random() < explore:
            shift = kernel.AGENT_BITS * agent
            drawn = np.int64(_uniform_useful(s, k, agent, rng))
            packed = (packed & ~(np.int64(kernel.AGENT_MASK) << shift)) | (drawn << shift)
    return packed


#: Trajectories in a row that meet no new state after which a stream stops sampling: a
#: short belt's team reaches fewer states a stage than it is asked for, and each step of
#: a trajectory after the first round costs a backup.
STALE = 100


@njit(cache=True, nogil=True)
def sample_team_states(start, p, rule, horizon, per_stage, explore, rng, table, tail, choice,
                       rounds):  # fmt: skip
    """`learning.sample_states` for a team: [horizon, per_stage, row size] states and
    [horizon] counts, distinct by their finest key, until `STALE` trajectories in a row
    meet nothing new. Without the GIL."""
    k = step_constants(p)
    agents = k.humans + k.robots
    row_size = start.shape[0]
    gx, tw = team_work(k.n, agents, row_size, choice != CHOICE_IN_TURN)
    states = np.zeros((horizon, per_stage, row_size), dtype=np.int64)
    found = np.zeros(horizon, dtype=np.int64)
    seen = np.full(power_of_two(4 * per_stage * horizon), EMPTY, dtype=np.int64)
    cur = np.empty(row_size, dtype=np.int64)
    nxt = np.empty(row_size, dtype=np.int64)
    t_at = belt_column(k.humans, k.robots) + 3
    tries = 0
    stale = 0  # trajectories in a row that met no new state
    while tries < 20 * per_stage and found[horizon - 1] < per_stage and stale < STALE:
        tries += 1
        stale += 1
        cur[:] = start
        while cur[t_at] < horizon:
            t = cur[t_at]
            if found[t] < per_stage:
                key = team_key(cur, k, 0)
                slot = slot_of(seen, 0, seen.shape[0], key)
                if seen[slot] == EMPTY:
                    seen[slot] = key
                    states[t, found[t], :] = cur
                    found[t] += 1
                    stale = 0
            packed = _behaviour(cur, p, k, rule, explore, rng, table, horizon, tail, choice,
                                rounds, gx, tw)  # fmt: skip
            kernel.team_step_called(cur, nxt, packed, p, rng, kernel.ARRIVAL_RANDOM)
            cur[:] = nxt
    return states, found


@njit(cache=True)
def _back_up(rows, lo, hi, p, horizon, tail, keys, values, offsets, rule, choice, rounds, best):
    """best[i] = rows[i]'s one-step backup, lo <= i < hi, with work arrays of its own."""
    k = step_constants(p)
    gx, tw = team_work(k.n, k.humans + k.robots, rows.shape[1], choice != CHOICE_IN_TURN)
    for i in range(lo, hi):
        best[i] = team_backup(rows[i], p, horizon, tail, keys, values, offsets, rule, choice,
                              rounds, gx, tw)[0]  # fmt: skip


@njit(cache=True, parallel=True)
def fit_team(states, found, p, horizon, tail, keys, values, offsets, chunks, rule, choice,
             rounds):  # fmt: skip
    """`learning.fit` for a team: each stage's states backed up on the next stage's values,
    in `chunks` pieces a stage on Numba's threads."""
    k = step_constants(p)
    for t in range(horizon - 1, -1, -1):
        m = found[t]
        best = np.empty(m, dtype=np.float64)
        rows = states[t]
        for c in prange(chunks):
            _back_up(rows, c * m // chunks, (c + 1) * m // chunks, p, horizon, tail, keys,
                     values, offsets, rule, choice, rounds, best)  # fmt: skip
        add_team_stage(keys, values, offsets, t, rows, m, k, best)


@njit(cache=True)
def team_finest_keys(rows, p):
    """[len(rows)] the finest key of each team row."""
    k = step_constants(p)
    out = np.empty(rows.shape[0], dtype=np.int64)
    for i in range(rows.shape[0]):
        out[i] = team_key(rows[i], k, 0)
    return out
