"""The compiled MCTS loop: selection (UCB1), expansion, rollout, backup.

Everything here runs in nopython mode over the arrays of `mcts_tree.SearchTree`
and the kernel's state rows; the only randomness is the Generator passed in.
`run_iterations` does a bounded number of iterations and returns, so the caller
can keep a wall-clock deadline between calls and grow the tree.
"""

import math

import numpy as np
from numba import njit

from ..conveyor.config import P_N
from ..conveyor.kernel import ARRIVAL_RANDOM, sample_step, step_reward
from ..conveyor.layout import STATE_SIZE, row_equals
from .mcts_tree import (
    C_EDGES,
    C_NODES,
    E_ACTION,
    E_FIRST_CHILD,
    E_NEXT_EDGE,
    E_VISITS,
    N_CURSOR,
    N_DEPTH,
    N_FIRST_ACTION,
    N_FIRST_EDGE,
    N_NEXT_SIBLING,
    N_ORDER_OFFSET,
    N_TRIED,
    N_VISITS,
    NONE,
    ROOT,
)
from .rules import heuristic_choice, resolve_random_cell

ROLLOUT_RANDOM = 0
ROLLOUT_HEURISTIC = 1


@njit(cache=True, inline="always")
def rollout_action(s, p, n_actions, rollout, rest_threshold, rng):
    """The joint action a rollout takes in state `s`."""
    if rollout == ROLLOUT_HEURISTIC:
        robot, human = heuristic_choice(s, p, rest_threshold)
        return resolve_random_cell(robot, n_actions - 4, rng), human
    return rng.integers(0, n_actions), rng.integers(0, n_actions)


@njit(cache=True, inline="always")
def rollout_value(s, p, n_actions, depth, discount, rollout, rest_threshold, rng):
    """Discounted return of `depth` steps of the rollout policy from `s` (s is overwritten)."""
    total = 0.0
    weight = 1.0
    for _ in range(depth):
        robot, human = rollout_action(s, p, n_actions, rollout, rest_threshold, rng)
        sample_step(s, s, robot, human, p, rng, ARRIVAL_RANDOM)
        total += weight * step_reward(s, p)
        weight *= discount
    return total


@njit(cache=True, inline="always")
def _new_node(nodes, states, counts, state, depth, offset):
    node = counts[C_NODES]
    counts[C_NODES] += 1
    nodes[node, N_VISITS] = 0
    nodes[node, N_DEPTH] = depth
    nodes[node, N_FIRST_EDGE] = NONE
    nodes[node, N_TRIED] = 0
    nodes[node, N_NEXT_SIBLING] = NONE
    nodes[node, N_ORDER_OFFSET] = offset
    nodes[node, N_CURSOR] = 0
    nodes[node, N_FIRST_ACTION] = NONE
    states[node, :] = state
    return node


@njit(cache=True, inline="always")
def _new_edge(nodes, edges, edge_value, counts, node, action):
    e = counts[C_EDGES]
    counts[C_EDGES] += 1
    edges[e, E_ACTION] = action
    edges[e, E_VISITS] = 0
    edges[e, E_NEXT_EDGE] = nodes[node, N_FIRST_EDGE]
    edges[e, E_FIRST_CHILD] = NONE
    edge_value[e] = 0.0
    nodes[node, N_FIRST_EDGE] = e
    nodes[node, N_TRIED] += 1
    return e


@njit(cache=True, inline="always")
def _next_untried(
    nodes, node, state, order, p, n_actions, rollout, rest_threshold, rollout_first, rng
):
    """The joint action a node expands next.

    With `rollout_first`, a node's first expansion is the rollout policy's own
    action, so a fresh node is first valued by following that policy from it;
    then the permutation `order` from the node's offset, skipping that action.
    """
    n_joint = n_actions * n_actions
    if rollout_first and nodes[node, N_TRIED] == 0:
        robot, human = rollout_action(state, p, n_actions, rollout, rest_threshold, rng)
        action = robot * n_actions + human
        nodes[node, N_FIRST_ACTION] = action
        return action
    offset = nodes[node, N_ORDER_OFFSET]
    action = order[(offset + nodes[node, N_CURSOR]) % n_joint]
    nodes[node, N_CURSOR] += 1
    if action == nodes[node, N_FIRST_ACTION]:
        action = order[(offset + nodes[node, N_CURSOR]) % n_joint]
        nodes[node, N_CURSOR] += 1
    return action


@njit(cache=True, inline="always")
def _arms_allowed(visits, n_joint, widening):
    """How many joint actions a node visited `visits` times may have: all of them for plain
    UCB1 (widening 0), else ceil((visits + 1) ** widening) (progressive widening)."""
    if widening <= 0.0:
        return n_joint
    return min(n_joint, np.int64(math.ceil((visits + 1) ** widening)))


@njit(cache=True, inline="always")
def _ucb_edge(nodes, edges, edge_value, node, exploration):
    """The edge maximising mean + c * sqrt(ln N(node) / N(edge)); ties: the first found."""
    log_n = math.log(nodes[node, N_VISITS])
    best = NONE
    best_score = -np.inf
    e = nodes[node, N_FIRST_EDGE]
    while e != NONE:
        visits = edges[e, E_VISITS]
        score = edge_value[e] / visits + exploration * math.sqrt(log_n / visits)
        if score > best_score:
            best_score = score
            best = e
        e = edges[e, E_NEXT_EDGE]
    return best


@njit(cache=True, inline="always")
def _find_child(edges, nodes, states, e, state):
    child = edges[e, E_FIRST_CHILD]
    while child != NONE:
        if row_equals(states, child, state):
            return child
        child = nodes[child, N_NEXT_SIBLING]
    return NONE


@njit(cache=True, inline="always")
def _attach_child(edges, nodes, e, child):
    nodes[child, N_NEXT_SIBLING] = edges[e, E_FIRST_CHILD]
    edges[e, E_FIRST_CHILD] = child


@njit(cache=True)
def init_tree(nodes, states, counts, root_state):
    counts[C_NODES] = 0
    counts[C_EDGES] = 0
    _new_node(nodes, states, counts, root_state, 0, 0)


@njit(cache=True)
def run_iterations(
    nodes,
    states,
    edges,
    edge_value,
    counts,
    order,
    p,
    iterations,
    exploration,
    max_depth,
    discount,
    rollout,
    rollout_depth,
    rest_threshold,
    rollout_first,
    widening,
    rng,
):
    """Run `iterations` MCTS iterations on the tree rooted at node ROOT.

    `order` [A] is a permutation of the joint actions; a node tries its untried
    actions in that order, starting at its own random offset (after the rollout
    policy's action, with `rollout_first`). With `widening` > 0 a node visited
    N times considers only its first ceil((N + 1) ** widening) actions in that
    order. The tree must have room for `iterations` more nodes and edges.
    """
    n_actions = np.int64(p[P_N]) + 4
    n_joint = n_actions * n_actions
    path_nodes = np.empty(max_depth + 2, dtype=np.int64)
    path_edges = np.empty(max_depth + 2, dtype=np.int64)
    path_rewards = np.empty(max_depth + 2, dtype=np.float64)
    cur = np.empty(STATE_SIZE, dtype=np.int64)
    for _ in range(iterations):
        node = ROOT
        length = 0
        cur[:] = states[ROOT]
        leaf_value = 0.0
        while True:
            path_nodes[length] = node
            if nodes[node, N_DEPTH] >= max_depth:
                leaf_value = rollout_value(
                    cur, p, n_actions, rollout_depth, discount, rollout, rest_threshold, rng
                )
                break
            tried = nodes[node, N_TRIED]
            expanding = tried < _arms_allowed(nodes[node, N_VISITS], n_joint, widening)
            if expanding:
                action = _next_untried(
                    nodes,
                    node,
                    cur,
                    order,
                    p,
                    n_actions,
                    rollout,
                    rest_threshold,
                    rollout_first,
                    rng,
                )
                e = _new_edge(nodes, edges, edge_value, counts, node, action)
            else:
                e = _ucb_edge(nodes, edges, edge_value, node, exploration)
                action = edges[e, E_ACTION]
            sample_step(cur, cur, action // n_actions, action % n_actions, p, rng, ARRIVAL_RANDOM)
            path_edges[length] = e
            path_rewards[length] = step_reward(cur, p)
            length += 1
            child = NONE if expanding else _find_child(edges, nodes, states, e, cur)
            if child == NONE:
                child = _new_node(
                    nodes, states, counts, cur, nodes[node, N_DEPTH] + 1, rng.integers(0, n_joint)
                )
                _attach_child(edges, nodes, e, child)
                path_nodes[length] = child
                leaf_value = rollout_value(
                    cur, p, n_actions, rollout_depth, discount, rollout, rest_threshold, rng
                )
                break
            node = child
        # Backup: the leaf, then every edge and node on the path, from the bottom up.
        nodes[path_nodes[length], N_VISITS] += 1
        value = leaf_value
        for k in range(length - 1, -1, -1):
            value = path_rewards[k] + discount * value
            e = path_edges[k]
            edges[e, E_VISITS] += 1
            edge_value[e] += value
            nodes[path_nodes[k], N_VISITS] += 1


@njit(cache=True)
def best_root_action(nodes, edges, edge_value):
    """The root's most visited joint action; ties: the higher mean return."""
    best = NONE
    best_visits = -1
    best_mean = -np.inf
    e = nodes[ROOT, N_FIRST_EDGE]
    while e != NONE:
        visits = edges[e, E_VISITS]
        mean = edge_value[e] / visits if visits > 0 else -np.inf
        if visits > best_visits or (visits == best_visits and mean > best_mean):
            best, best_visits, best_mean = e, visits, mean
        e = edges[e, E_NEXT_EDGE]
    return edges[best, E_ACTION]
