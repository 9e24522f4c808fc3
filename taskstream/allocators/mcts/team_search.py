"""The compiled MCTS loop for a team: `search.run_iterations` over a team's joint actions.

A team of K humans and M robots has (n + 4)^(K + M) joint actions, too many to list
in a permutation once the team grows (17^6, about 24 million, for 3 + 3 at n = 13), so
a node tries its untried arms in the order offset, offset + stride, offset + 2 stride,
... modulo their number: with the stride coprime to it (the allocator picks one), a full
cycle from the node's own random offset, held in no array. An arm's index counts the
agents' actions in base n + 4, the kernel's order (humans, then robots); an edge holds
the joint action packed as the kernel takes it (`kernel.agent_value`). The step
(`kernel.team_step_called`) and the rule (`team_rule_action`) are called, not inlined: each
inlined call site would compile its own copy (minutes), where called they are the
trials' and the rule allocators' compiled functions. Everything else
(selection, widening, the floor, backup, the decision) is the pair's loop's, helper
for helper; the step is `sample_team_step`, the rollouts `team_rule_choice` or uniform
actions.
"""

import math

import numpy as np
from numba import njit

from ...conveyor.constants import step_constants
from ...conveyor.kernel import (
    AGENT_BITS,
    ARRIVAL_RANDOM,
    agent_value,
    can_pickup,
    can_putdown,
    draw_below,
    team_step_called,
    team_step_reward,
)
from ...conveyor.layout import agent_column, belt_column, state_size
from ..rules.choice import PACKED_RANDOM_CELL, team_rule_action
from .search import (
    _attach_child,
    _find_child,
    _new_edge,
    _new_node,
    _ucb_edge,
    back_up,
    best_root_edge,
    expands_among,
    read_settings,
)
from .tree import (
    C_NODES,
    E_ACTION,
    N_CURSOR,
    N_DEPTH,
    N_FIRST_ACTION,
    N_ORDER_OFFSET,
    N_TRIED,
    N_VISITS,
    NONE,
    ROOT,
)


@njit(cache=True, inline="always")
def _is_legal(s, k, agent, action):
    """Whether `action` is legal for `agent` in the authors' sense (`masks.is_legal`)."""
    n = k.n
    c = agent_column(k.humans, agent)
    if action == n:
        return can_pickup(s[c], s[c + 1], s[belt_column(k.humans, k.robots)], n)
    if action == n + 2:
        return can_putdown(s[c], s[c + 1], n)
    return True


@njit(cache=True, inline="always")
def _legal_count(s, k, agent):
    n = k.n
    return n + 2 + np.int64(_is_legal(s, k, agent, n)) + np.int64(_is_legal(s, k, agent, n + 2))


@njit(cache=True, inline="always")
def _arm_count(s, k, agents, n_actions, legal_only):
    if not legal_only:
        return n_actions**agents
    count = np.int64(1)
    for a in range(agents):
        count *= _legal_count(s, k, a)
    return count


@njit(cache=True, inline="always")
def _packed(index, agents, n_actions):
    """Arm `index` (base n + 4, agent 0 lowest) as the packed joint action."""
    packed = np.int64(0)
    for a in range(agents):
        packed |= (index % n_actions) << (AGENT_BITS * a)
        index //= n_actions
    return packed


@njit(cache=True, inline="always")
def _all_legal(s, k, agents, packed):
    for a in range(agents):  # noqa: SIM110 (numba compiles the loop, not all())
        if not _is_legal(s, k, a, agent_value(packed, a)):
            return False
    return True


@njit(cache=True, inline="always")
def _team_step(s, action, p, k, rng):
    """One sampled step of the team, in place, and its reward."""
    team_step_called(s, s, action, p, rng, ARRIVAL_RANDOM)
    return team_step_reward(s, p, k)


@njit(cache=True)
def _rollout_action(s, p, k, agents, o, rule, rng):
    """The packed joint action a rollout takes in `s`: the rule's for every agent (a
    robot's random cell drawn), or uniform actions (legal ones only, if so set)."""
    n_actions = k.n + 4
    if o.heuristic:
        packed = team_rule_action(s, p, rule)
        for a in range(k.humans, agents):
            if agent_value(packed, a) == PACKED_RANDOM_CELL:
                shift = AGENT_BITS * a
                packed = (packed & ~(PACKED_RANDOM_CELL << shift)) | (draw_below(rng, k.n) << shift)
        return packed
    packed = np.int64(0)
    for a in range(agents):
        if o.legal_only:
            pick = draw_below(rng, _legal_count(s, k, a))
            action = np.int64(0)
            while True:  # the pick-th legal action, in index order
                if _is_legal(s, k, a, action):
                    if pick == 0:
                        break
                    pick -= 1
                action += 1
        else:
            action = draw_below(rng, n_actions)
        packed |= action << (AGENT_BITS * a)
    return packed


@njit(cache=True, inline="always")
def _peek_untried(nodes, node, s, k, agents, n_joint, stride, o):
    """(the next untried arm in the node's cycle, the cursor after it), or (NONE, cursor)."""
    offset = nodes[node, N_ORDER_OFFSET]
    cursor = nodes[node, N_CURSOR]
    n_actions = k.n + 4
    while cursor < n_joint:
        index = (offset + cursor * stride) % n_joint
        cursor += 1
        action = _packed(index, agents, n_actions)
        if action == nodes[node, N_FIRST_ACTION]:
            continue
        if o.legal_only and not _all_legal(s, k, agents, action):
            continue
        return action, cursor
    return NONE, cursor


@njit(cache=True, inline="always")
def _next_untried(nodes, node, s, p, k, agents, n_joint, stride, o, rule, rng):
    if o.rollout_first and nodes[node, N_TRIED] == 0:
        action = _rollout_action(s, p, k, agents, o, rule, rng)
        nodes[node, N_FIRST_ACTION] = action
        return action
    action, cursor = _peek_untried(nodes, node, s, k, agents, n_joint, stride, o)
    nodes[node, N_CURSOR] = cursor
    return action


@njit(cache=True, nogil=True)
def run_team_iterations(
    nodes, states, edges, edge_value, counts, p, iterations, opts, rule, stride, rng
):
    """`search.run_iterations` for the team of `p`: `stride` (coprime to the number of
    joint actions) orders each node's untried arms from its random offset; the tree's
    rows are the team's (`layout.state_size`)."""
    k = step_constants(p)
    agents = k.humans + k.robots
    n_joint = (k.n + 4) ** agents
    o = read_settings(opts)
    floored = o.unpulled_floor > 0.0
    path_nodes = np.empty(o.max_depth + 2, dtype=np.int64)
    path_edges = np.empty(o.max_depth + 2, dtype=np.int64)
    path_rewards = np.empty(o.max_depth + 2, dtype=np.float64)
    cur = np.empty(state_size(k.humans, k.robots), dtype=np.int64)
    for _ in range(iterations):
        node = ROOT
        length = 0
        cur[:] = states[ROOT]
        while True:
            path_nodes[length] = node
            if nodes[node, N_DEPTH] >= o.max_depth:
                break
            n_arms = _arm_count(cur, k, agents, k.n + 4, o.legal_only)
            expanding = expands_among(nodes, edges, edge_value, node, n_arms, o)
            if expanding:
                action = _next_untried(
                    nodes, node, cur, p, k, agents, n_joint, stride, o, rule, rng
                )
                e = _new_edge(nodes, edges, edge_value, counts, node, action)
            else:
                log_n = math.log(nodes[node, N_VISITS] + (1 if floored else 0))
                e, _ = _ucb_edge(nodes, edges, edge_value, node, o.exploration, log_n)
                action = edges[e, E_ACTION]
            path_edges[length] = e
            path_rewards[length] = _team_step(cur, action, p, k, rng)
            if length == 0 and not o.root_reward:
                path_rewards[length] = 0.0
            length += 1
            child = NONE if expanding else _find_child(edges, nodes, states, e, cur)
            if child == NONE:
                offset = 0 if floored else draw_below(rng, n_joint)
                child = _new_node(nodes, states, counts, cur, nodes[node, N_DEPTH] + 1, offset)
                _attach_child(edges, nodes, e, child)
                path_nodes[length] = child
                break
            node = child
        total = 0.0
        weight = 1.0
        for _ in range(o.rollout_depth):
            action = _rollout_action(cur, p, k, agents, o, rule, rng)
            total += weight * _team_step(cur, action, p, k, rng)
            weight *= o.discount
        back_up(nodes, edges, edge_value, path_nodes, path_edges, path_rewards, length, total,
                o.discount)  # fmt: skip
    return counts[C_NODES]


@njit(cache=True)
def best_team_root_action(nodes, states, edges, edge_value, p, opts, stride):
    """`search.best_root_action` for a team: the packed joint action the search plays."""
    k = step_constants(p)
    agents = k.humans + k.robots
    o = read_settings(opts)
    best, best_mean = best_root_edge(nodes, edges, edge_value, o.by_mean)
    root = states[ROOT]
    n_arms = _arm_count(root, k, agents, k.n + 4, o.legal_only)
    if o.by_mean and best_mean < 0.0 and nodes[ROOT, N_TRIED] < n_arms:
        n_joint = (k.n + 4) ** agents
        action, _ = _peek_untried(nodes, ROOT, root, k, agents, n_joint, stride, o)
        if action != NONE:
            return action
    return edges[best, E_ACTION]
