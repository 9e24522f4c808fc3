"""The search tree of MCTS as preallocated arrays indexed by node and edge id.

A *node* is a state the search reached; an *edge* is a joint action tried at a
node. Sampling an edge's outcome through the model gives a successor state; the
edge's children are the distinct successors seen so far, kept as a linked list
(`FIRST_CHILD`, then each child's `NEXT_SIBLING`). A node's edges are a linked
list too (`FIRST_EDGE`, then `NEXT_EDGE`). Each iteration adds at most one node
and one edge, so `capacity` iterations never overflow a tree of `capacity + 1`
nodes and edges. The root is node `ROOT`.
"""

from __future__ import annotations

import numpy as np

from ...conveyor.layout import STATE_SIZE

ROOT = 0
NONE = -1

# Columns of `nodes` [N, NODE_FIELDS], int64.
N_VISITS = 0
N_DEPTH = 1
N_FIRST_EDGE = 2
N_TRIED = 3  # edges created so far; the node is fully expanded when all joint actions are
N_NEXT_SIBLING = 4
N_ORDER_OFFSET = 5  # where this node starts in the search's action permutation
N_CURSOR = 6  # how far along that permutation its expansions have gone
N_FIRST_ACTION = 7  # the joint action expanded first (the rollout policy's), or NONE
NODE_FIELDS = 8

# Columns of `edges` [E, EDGE_FIELDS], int64.
E_ACTION = 0  # joint action index: robot * (n + 4) + human
E_VISITS = 1
E_NEXT_EDGE = 2
E_FIRST_CHILD = 3
EDGE_FIELDS = 4

# Slots of `counts` [2], int64.
C_NODES = 0
C_EDGES = 1


class SearchTree:
    """The arrays of one search, reused from decision to decision and grown on demand."""

    def __init__(self, capacity: int = 1024, width: int = STATE_SIZE) -> None:
        self.width = width
        """Columns of a state row: a pair's STATE_SIZE, or a team's."""
        self._allocate(max(int(capacity), 16))

    def _allocate(self, capacity: int) -> None:
        self.capacity = capacity
        self.nodes = np.full((capacity, NODE_FIELDS), NONE, dtype=np.int64)  # [N, NODE_FIELDS]
        self.states = np.zeros((capacity, self.width), dtype=np.int64)  # [N, width]
        self.edges = np.full((capacity, EDGE_FIELDS), NONE, dtype=np.int64)  # [E, EDGE_FIELDS]
        self.edge_value = np.zeros(capacity, dtype=np.float64)  # [E] sum of returns
        self.counts = np.zeros(2, dtype=np.int64)

    def ensure(self, capacity: int) -> None:
        """Make room for `capacity` nodes and edges, keeping what is stored."""
        if capacity <= self.capacity:
            return
        old = (self.nodes, self.states, self.edges, self.edge_value, self.counts)
        self._allocate(max(capacity, 2 * self.capacity))
        used_nodes, used_edges = int(old[4][C_NODES]), int(old[4][C_EDGES])
        self.nodes[:used_nodes] = old[0][:used_nodes]
        self.states[:used_nodes] = old[1][:used_nodes]
        self.edges[:used_edges] = old[2][:used_edges]
        self.edge_value[:used_edges] = old[3][:used_edges]
        self.counts[:] = old[4]

    @property
    def n_nodes(self) -> int:
        return int(self.counts[C_NODES])

    @property
    def n_edges(self) -> int:
        return int(self.counts[C_EDGES])

    def root_edges(self) -> list[tuple[int, int, float]]:
        """(joint action, visits, mean return) of every edge tried at the root."""
        out = []
        e = int(self.nodes[ROOT, N_FIRST_EDGE])
        while e != NONE:
            visits = int(self.edges[e, E_VISITS])
            mean = self.edge_value[e] / visits if visits else float("nan")
            out.append((int(self.edges[e, E_ACTION]), visits, float(mean)))
            e = int(self.edges[e, E_NEXT_EDGE])
        return out
