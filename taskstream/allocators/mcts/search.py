"""The compiled MCTS loop: selection (UCB1), expansion, rollout, backup.

Everything here runs in nopython mode over the arrays of `tree.SearchTree`
and the kernel's state rows; the only randomness is the Generator passed in.
`run_iterations` does a bounded number of iterations and returns, so the caller
can keep a wall-clock deadline between calls and grow the tree.

The search's settings travel as one float64 vector (`O_*` slots), so that the
authors' variant (docs/scenario.md) is a set of values, not a second search: legal
actions only, a one-level tree (max_depth 1), undiscounted values without the root
step's reward, UCB1 with a floor for unpulled arms, the decision by mean.

The loop reads the settings (`Settings`) and the scenario's constants
(`constants.StepConstants`) once, before its first iteration, and hands both down as
tuples of scalars: read from their arrays at every step they cost loads and
reference counts (docs/performance.md).
"""

import math
from collections import namedtuple

import numpy as np
from numba import njit

from ...conveyor.config import P_N
from ...conveyor.constants import step_constants
from ...conveyor.kernel import ARRIVAL_RANDOM, draw_below, sample_step_with, step_reward
from ...conveyor.layout import STATE_SIZE, row_equals
from ...conveyor.masks import HUMAN, ROBOT, is_legal, legal_count, nth_legal
from ..rules.choice import read_rule, resolve_random_cell, rule_choice_with
from .tree import (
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

ROLLOUT_RANDOM = 0
ROLLOUT_HEURISTIC = 1
DECIDE_VISITS = 0
DECIDE_MEAN = 1

# Slots of the settings vector `opts`.
O_EXPLORATION = 0  # UCB1's c
O_MAX_DEPTH = 1  # deepest node below the root; 1 is a flat bandit over the root's arms
O_DISCOUNT = 2  # along the tree and the rollouts
O_ROLLOUT = 3  # ROLLOUT_RANDOM or ROLLOUT_HEURISTIC
O_ROLLOUT_DEPTH = 4
O_ROLLOUT_FIRST = 5  # 1: a node's first arm is the rollout policy's action
O_WIDENING = 6  # progressive widening exponent; 0: every arm is tried first
O_LEGAL_ONLY = 7  # 1: arms and random rollouts use legal actions only
O_ROOT_REWARD = 8  # 0: the root step's own reward is left out of the values
O_UNPULLED_FLOOR = 9  # > 0: UCB1 over every arm, an unpulled one counting this many visits
O_DECISION = 10  # DECIDE_VISITS or DECIDE_MEAN
N_OPTS = 11

#: The settings vector read into scalars (`read_settings`), the flags as booleans.
Settings = namedtuple(
    "Settings",
    (
        "exploration",
        "max_depth",
        "discount",
        "heuristic",
        "rollout_depth",
        "rollout_first",
        "widening",
        "legal_only",
        "root_reward",
        "unpulled_floor",
        "by_mean",
    ),
)


@njit(cache=True, inline="always")
def read_settings(opts):
    """The `Settings` of the vector `opts` [N_OPTS]."""
    return Settings(
        opts[O_EXPLORATION],
        np.int64(opts[O_MAX_DEPTH]),
        opts[O_DISCOUNT],
        opts[O_ROLLOUT] == ROLLOUT_HEURISTIC,
        np.int64(opts[O_ROLLOUT_DEPTH]),
        opts[O_ROLLOUT_FIRST] == 1,
        opts[O_WIDENING],
        opts[O_LEGAL_ONLY] == 1,
        opts[O_ROOT_REWARD] != 0,
        opts[O_UNPULLED_FLOOR],
        opts[O_DECISION] == DECIDE_MEAN,
    )


@njit(cache=True, inline="always")
def _joint_is_legal(s, action, n_actions, p):
    return is_legal(s, ROBOT, action // n_actions, p) and is_legal(s, HUMAN, action % n_actions, p)


@njit(cache=True, inline="always")
def rollout_action(s, p, k, n_actions, o, r, rng):
    """The joint action a rollout takes in state `s` (`k`: `p`'s constants, `o`: the
    `Settings`, `r`: the rollout policy's `Rule`)."""
    if o.heuristic:
        robot, human = rule_choice_with(s, k, r)
        return resolve_random_cell(robot, n_actions - 4, rng), human
    if o.legal_only:
        robot = nth_legal(s, ROBOT, draw_below(rng, legal_count(s, ROBOT, p)), p)
        human = nth_legal(s, HUMAN, draw_below(rng, legal_count(s, HUMAN, p)), p)
        return robot, human
    return draw_below(rng, n_actions), draw_below(rng, n_actions)


@njit(cache=True, inline="always")
def rollout_value(s, p, k, n_actions, o, r, rng):
    """Discounted return of the rollout policy's steps from `s` (s is overwritten)."""
    total = 0.0
    weight = 1.0
    discount = o.discount
    for _ in range(o.rollout_depth):
        robot, human = rollout_action(s, p, k, n_actions, o, r, rng)
        sample_step_with(s, s, robot, human, p, k, rng, ARRIVAL_RANDOM)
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
def _arm_count(state, p, n_joint, o):
    """How many arms a node in `state` has: every joint action, or the legal ones."""
    if o.legal_only:
        return legal_count(state, ROBOT, p) * legal_count(state, HUMAN, p)
    return n_joint


@njit(cache=True, inline="always")
def _peek_untried(nodes, node, state, order, p, n_actions, o):
    """(the next untried arm in the node's order, the cursor after it), or (NONE, cursor).

    The order is the permutation `order` from the node's offset, skipping the arm
    expanded first and, with legal actions only, the illegal ones.
    """
    n_joint = n_actions * n_actions
    offset = nodes[node, N_ORDER_OFFSET]
    cursor = nodes[node, N_CURSOR]
    legal_only = o.legal_only
    while cursor < n_joint:
        action = order[(offset + cursor) % n_joint]
        cursor += 1
        if action == nodes[node, N_FIRST_ACTION]:
            continue
        if legal_only and not _joint_is_legal(state, action, n_actions, p):
            continue
        return action, cursor
    return NONE, cursor


@njit(cache=True, inline="always")
def _next_untried(nodes, node, state, order, p, k, n_actions, o, r, rng):
    """The joint action a node expands next.

    With O_ROLLOUT_FIRST, a node's first expansion is the rollout policy's own
    action, so a fresh node is first valued by following that policy from it;
    then the node's order (`_peek_untried`).
    """
    first = o.rollout_first and nodes[node, N_TRIED] == 0
    if first:
        robot, human = rollout_action(state, p, k, n_actions, o, r, rng)
        action = robot * n_actions + human
        nodes[node, N_FIRST_ACTION] = action
        return action
    action, cursor = _peek_untried(nodes, node, state, order, p, n_actions, o)
    nodes[node, N_CURSOR] = cursor
    return action


@njit(cache=True, inline="always")
def _arms_allowed(visits, n_arms, widening):
    """How many arms a node visited `visits` times may have: all of them for plain
    UCB1 (widening 0), else ceil((visits + 1) ** widening) (progressive widening)."""
    if widening <= 0.0:
        return n_arms
    return min(n_arms, np.int64(math.ceil((visits + 1) ** widening)))


@njit(cache=True, inline="always")
def _ucb_edge(nodes, edges, edge_value, node, exploration, log_n):
    """(edge, score) maximising mean + c * sqrt(log_n / N(edge)); ties: the first found."""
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
    return best, best_score


@njit(cache=True, inline="always")
def _expands(nodes, edges, edge_value, node, state, order, p, n_actions, o):
    """Whether the node tries a new arm now (else UCB1 picks among its edges).

    Plain UCB1 tries every arm first (or, widened, as many as its visits allow).
    With an unpulled floor (the authors' rule), every arm competes at once: an
    unpulled one scores c * sqrt(ln(N + 1) / floor), N + 1 counting from 1.
    """
    return expands_among(
        nodes, edges, edge_value, node, _arm_count(state, p, n_actions * n_actions, o), o
    )


@njit(cache=True, inline="always")
def expands_among(nodes, edges, edge_value, node, n_arms, o):
    """`_expands` for a node of `n_arms` arms (a pair's or a team's)."""
    tried = nodes[node, N_TRIED]
    visits = nodes[node, N_VISITS]
    floor = o.unpulled_floor
    widening = o.widening
    exploration = o.exploration
    if tried >= n_arms:
        return False
    if floor <= 0.0:
        return tried < _arms_allowed(visits, n_arms, widening)
    if tried == 0:
        return True
    log_n = math.log(visits + 1)
    _, best_score = _ucb_edge(nodes, edges, edge_value, node, exploration, log_n)
    return exploration * math.sqrt(log_n / floor) > best_score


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


@njit(cache=True, nogil=True)
def run_iterations(nodes, states, edges, edge_value, counts, order, p, iterations, opts, rule, rng):
    """Run `iterations` MCTS iterations on the tree rooted at node ROOT.

    `order` [A] lists the joint actions; a node tries its untried arms in that order,
    from its own random offset (after the rollout policy's action, with
    O_ROLLOUT_FIRST), or from the start under an unpulled floor. With widening > 0 a
    node visited N times considers only its first ceil((N + 1) ** widening) arms.
    `opts` [N_OPTS] holds the settings, `rule` the rollout policy's rule vector. The
    tree must have room for `iterations` more nodes and edges.
    """
    n_actions = np.int64(p[P_N]) + 4
    n_joint = n_actions * n_actions
    k = step_constants(p)
    o = read_settings(opts)
    r = read_rule(rule)
    floored = o.unpulled_floor > 0.0
    path_nodes = np.empty(o.max_depth + 2, dtype=np.int64)
    path_edges = np.empty(o.max_depth + 2, dtype=np.int64)
    path_rewards = np.empty(o.max_depth + 2, dtype=np.float64)
    cur = np.empty(STATE_SIZE, dtype=np.int64)
    for _ in range(iterations):
        node = ROOT
        length = 0
        cur[:] = states[ROOT]
        # Selection and expansion, down to a node at max_depth or a new one: the leaf.
        while True:
            path_nodes[length] = node
            if nodes[node, N_DEPTH] >= o.max_depth:
                break
            expanding = _expands(nodes, edges, edge_value, node, cur, order, p, n_actions, o)
            if expanding:
                action = _next_untried(nodes, node, cur, order, p, k, n_actions, o, r, rng)
                e = _new_edge(nodes, edges, edge_value, counts, node, action)
            else:
                log_n = math.log(nodes[node, N_VISITS] + (1 if floored else 0))
                e, _ = _ucb_edge(nodes, edges, edge_value, node, o.exploration, log_n)
                action = edges[e, E_ACTION]
            robot, human = action // n_actions, action % n_actions
            sample_step_with(cur, cur, robot, human, p, k, rng, ARRIVAL_RANDOM)
            path_edges[length] = e
            path_rewards[length] = step_reward(cur, p)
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
        # One rollout call: each call site would compile its own inlined copy of the kernel.
        leaf_value = rollout_value(cur, p, k, n_actions, o, r, rng)
        back_up(nodes, edges, edge_value, path_nodes, path_edges, path_rewards, length,
                leaf_value, o.discount)  # fmt: skip


@njit(cache=True, inline="always")
def back_up(nodes, edges, edge_value, path_nodes, path_edges, path_rewards, length, leaf, discount):
    """The backup: the leaf, then every edge and node on the path, from the bottom up."""
    nodes[path_nodes[length], N_VISITS] += 1
    value = leaf
    for i in range(length - 1, -1, -1):
        value = path_rewards[i] + discount * value
        e = path_edges[i]
        edges[e, E_VISITS] += 1
        edge_value[e] += value
        nodes[path_nodes[i], N_VISITS] += 1


@njit(cache=True)
def best_root_action(nodes, states, edges, edge_value, order, p, opts):
    """The joint action the search plays.

    DECIDE_VISITS: the root's most visited arm, ties: the higher mean. DECIDE_MEAN
    (the authors'): the highest mean, ties to the arm tried first, an untried arm
    counting 0 (the first of them in the root's order).
    """
    o = read_settings(opts)
    best, best_mean = best_root_edge(nodes, edges, edge_value, o.by_mean)
    n_actions = np.int64(p[P_N]) + 4
    root = states[ROOT]
    if (
        o.by_mean
        and best_mean < 0.0
        and nodes[ROOT, N_TRIED] < _arm_count(root, p, n_actions * n_actions, o)
    ):
        action, _ = _peek_untried(nodes, ROOT, root, order, p, n_actions, o)
        if action != NONE:
            return action
    return edges[best, E_ACTION]


@njit(cache=True, inline="always")
def best_root_edge(nodes, edges, edge_value, by_mean):
    """(the root's edge the search plays, its mean): the most visited, ties to the higher
    mean; or by mean (ties to the arm tried first), an unpulled arm counting -inf."""
    best = NONE
    best_visits = -1
    best_mean = -np.inf
    e = nodes[ROOT, N_FIRST_EDGE]
    while e != NONE:
        visits = edges[e, E_VISITS]
        mean = edge_value[e] / visits if visits > 0 else -np.inf
        if by_mean:  # edges run newest first: >= lets the first tried win a tie
            better = mean >= best_mean
        else:
            better = visits > best_visits or (visits == best_visits and mean > best_mean)
        if better:
            best, best_visits, best_mean = e, visits, mean
        e = edges[e, E_NEXT_EDGE]
    return best, best_mean
