"""A team's step, grouped agent by agent: what the team's exact solve and the team's
lookahead both build their backups on.

In the team's step (`kernel.team_outcome`, docs/scenario.md "A team") each agent's action
and outcome enter only through its tentative result: a human's `kernel.human_tentative`
(location, picks, puts, rest took effect), a robot's `kernel.robot_tentative_at`
(location, picks, puts); conflicts, fatigue, the belt and the counters are a
deterministic function of those. So each agent's (action, outcome) pairs are grouped by
that result, and the step runs once for each combination of groups (about
(n + 5)^agents kernel calls a state, where every joint action and outcome would be about
(n + 4)^agents (n + 1)^humans 3^robots). A joint action's expectation of anything the
successor decides is then Q(a_0, .., a_last) = sum over groups g of prod_i P_i(g_i | a_i)
W[g], contracted one agent at a time (`contract`).

The workspace (`group_workspace`) belongs to one thread; nothing here allocates.
"""

import numpy as np
from numba import njit

from . import kernel
from .layout import AT_HAS_BOX, AT_POS, belt_column, human_column, robot_column


@njit(cache=True)
def most_groups(n):
    """The most groups an agent's (action, outcome) pairs fall in: n gotos' landing
    cells, the drop-off, staying put, a pickup, a putdown, a rest."""
    return n + 5


@njit(cache=True)
def group_workspace(n, agents):
    """The arrays `group_outcomes` fills, for belt length n and `agents` agents:
    (failed, dests, probs [action, agent, case], counts [action, agent], group_of
    [agent, action, case], n_groups [agent], rep_action, rep_case, group keys
    [agent, group])."""
    width = n + 4
    cases = n + 1
    most = most_groups(n)
    return (
        np.zeros((width, agents, cases), dtype=np.int64),  # failed
        np.zeros((width, agents, cases), dtype=np.int64),  # dests
        np.zeros((width, agents, cases), dtype=np.float64),  # probs
        np.zeros((width, agents), dtype=np.int64),  # counts
        np.zeros((agents, width, cases), dtype=np.int64),  # group_of
        np.zeros(agents, dtype=np.int64),  # n_groups
        np.zeros((agents, most), dtype=np.int64),  # rep_action
        np.zeros((agents, most), dtype=np.int64),  # rep_case
        np.zeros((agents, most), dtype=np.int64),  # group keys
    )


@njit(cache=True)
def group_outcomes(s, p, k, x):
    """Group every agent's (action, outcome) pairs in team row `s` by its tentative result
    into the workspace `x` (`group_workspace`); returns the number of combinations of
    groups, the product of the agents' group counts."""
    failed, dests, probs, counts, group_of, n_groups, rep_action, rep_case, gkeys = x[:9]
    n = k.n
    humans = k.humans
    agents = humans + k.robots
    width = n + 4
    g = belt_column(humans, k.robots)
    belt = s[g]
    for a in range(width):
        everyone = np.int64(0)
        for agent in range(agents):
            everyone |= np.int64(a) << (kernel.AGENT_BITS * agent)
        kernel.team_agent_outcomes(s, everyone, p, k, failed[a], dests[a], probs[a], counts[a])
    for agent in range(agents):
        found = 0
        human = agent < humans
        column = human_column(humans, agent) if human else robot_column(humans, agent - humans)
        for a in range(width):
            for c in range(counts[a, agent]):
                if human:
                    pos, picks, puts, rested = kernel.human_tentative(
                        s[column + AT_POS], s[column + AT_HAS_BOX], belt, a,
                        failed[a, agent, c] == 1, dests[a, agent, c], k,
                    )  # fmt: skip
                    gk = ((pos * 2 + picks) * 2 + puts) * 2 + rested
                else:
                    pos, picks, puts = kernel.robot_tentative_at(
                        s, column, g, a, dests[a, agent, c], k
                    )
                    gk = (pos * 2 + picks) * 2 + puts
                group = found
                for e in range(found):
                    if gkeys[agent, e] == gk:
                        group = e
                        break
                if group == found:
                    if found == rep_action.shape[1]:
                        raise ValueError("an agent has more outcome groups than counted")
                    gkeys[agent, found] = gk
                    rep_action[agent, found] = a
                    rep_case[agent, found] = c
                    found += 1
                group_of[agent, a, c] = group
        n_groups[agent] = found
    total = 1
    for agent in range(agents):
        total *= n_groups[agent]
    return total


@njit(cache=True, inline="always")
def next_combination(digit, n_groups, agents):
    """Advance the counter `digit` over the combinations of groups, the last agent's
    fastest."""
    agent = agents - 1
    while agent >= 0:
        digit[agent] += 1
        if digit[agent] < n_groups[agent]:
            return
        digit[agent] = 0
        agent -= 1


@njit(cache=True, inline="always")
def combination_step(s, nxt, digit, arrival, p, x, agents):
    """Write into `nxt` the successor of `s` when agent i's tentative result is its group
    digit[i] (its first (action, outcome) pair stands for all), with `arrival` 0/1."""
    failed, dests, rep_action, rep_case = x[0], x[1], x[6], x[7]
    actions = np.int64(0)
    failed_bits = np.int64(0)
    landing = np.int64(0)
    for agent in range(agents):
        a = rep_action[agent, digit[agent]]
        c = rep_case[agent, digit[agent]]
        actions |= np.int64(a) << (kernel.AGENT_BITS * agent)
        failed_bits |= failed[a, agent, c] << agent
        landing |= dests[a, agent, c] << (kernel.AGENT_BITS * agent)
    kernel.team_outcome_called(s, nxt, actions, failed_bits, landing, arrival, p)


@njit(cache=True)
def contract(w, n_cols, col, total, x, width, agents, buf_a, buf_b):
    """Q of every joint action (a_0 most significant) for column `col` of w (combination
    g's entry at g n_cols + col), one agent's groups contracted into its actions at a
    time, the last agent first. Returns the buffer holding Q (width ** agents entries)."""
    counts, group_of, n_groups, probs = x[3], x[4], x[5], x[2]
    for combo in range(total):
        buf_a[combo] = w[combo * n_cols + col]
    src = buf_a
    dst = buf_b
    suffix = 1  # the joint actions of the agents already contracted
    prefix = total
    for agent in range(agents - 1, -1, -1):
        groups = n_groups[agent]
        prefix //= groups
        dst[: prefix * width * suffix] = 0.0
        for pre in range(prefix):
            for a in range(width):
                out = (pre * width + a) * suffix
                for c in range(counts[a, agent]):
                    pr = probs[a, agent, c]
                    inp = (pre * groups + group_of[agent, a, c]) * suffix
                    for s in range(suffix):
                        dst[out + s] += pr * src[inp + s]
        suffix *= width
        src, dst = dst, src
    return src
