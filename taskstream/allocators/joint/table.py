"""The joint search's memory: a transposition table of decision nodes, as flat arrays.

A node is a state the search reached, keyed by its row with `packed` and `missed`
zeroed: the search scores each delivery when it happens (`search.py`), so those two
counters do not change what is to come, and states that differ only in them share one
node, however they were reached. A node holds the human's arms; a human arm once tried
owns a *block*, the robot's arms given that human action, so a joint action costs two
choices of n + 4 arms each instead of one of (n + 4)^2. The table outlives a decision:
the next decision's root is usually already in it, with what was learnt about it.

Ids are row indices; `index` is an open-addressing hash set of node ids (-1: empty)
whose size is a power of two, at most half full.
"""

from __future__ import annotations

import numpy as np

from ...conveyor.layout import STATE_SIZE
from .index import NONE, rebuild_index, rebuild_team_index

# Slots of `counts`, int64.
C_NODES = 0
C_BLOCKS = 1


class JointTable:
    """The arrays of one search (one worker), reused across decisions and grown on demand.

    `capacity` nodes and as many blocks; `arms` = n + 4.
    """

    def __init__(self, arms: int, capacity: int = 4096) -> None:
        self.arms = arms
        self._allocate(max(int(capacity), 64))

    def _allocate(self, capacity: int) -> None:
        a = self.arms
        self.capacity = capacity
        self.keys = np.zeros((capacity, STATE_SIZE), dtype=np.int64)  # [N, STATE_SIZE]
        self.node_visits = np.zeros(capacity, dtype=np.int64)  # [N]
        self.prior = np.zeros((capacity, 2), dtype=np.int64)  # [N, (robot, human)] of the rule
        self.arm_visits = np.zeros((capacity, a), dtype=np.int64)  # [N, A] human arms
        self.arm_value = np.zeros((capacity, a), dtype=np.float64)  # [N, A] sums of returns
        self.arm_block = np.full((capacity, a), NONE, dtype=np.int64)  # [N, A] robot block
        self.block_visits = np.zeros((capacity, a), dtype=np.int64)  # [B, A] robot arms
        self.block_value = np.zeros((capacity, a), dtype=np.float64)  # [B, A]
        size = 1 << (4 * capacity - 1).bit_length()  # a power of two >= 4 capacity
        self.index = np.full(size, NONE, dtype=np.int64)  # hash set of node ids
        self.counts = np.zeros(2, dtype=np.int64)

    def clear(self) -> None:
        self.counts[:] = 0
        self.index[:] = NONE

    @property
    def n_nodes(self) -> int:
        return int(self.counts[C_NODES])

    @property
    def n_blocks(self) -> int:
        return int(self.counts[C_BLOCKS])

    def free(self) -> int:
        """How many nodes (and blocks) can still be made."""
        return self.capacity - max(self.n_nodes, self.n_blocks)

    @property
    def nbytes(self) -> int:
        return sum(
            a.nbytes
            for a in (
                self.keys, self.node_visits, self.prior, self.arm_visits, self.arm_value,
                self.arm_block, self.block_visits, self.block_value, self.index,
            )
        )  # fmt: skip

    def grow(self, capacity: int) -> None:
        """Make room for `capacity` nodes and blocks, keeping what is stored (rehashed)."""
        if capacity <= self.capacity:
            return
        old = self.__dict__.copy()
        used_nodes, used_blocks = self.n_nodes, self.n_blocks
        self._allocate(capacity)
        for name in ("keys", "node_visits", "prior", "arm_visits", "arm_value", "arm_block"):
            getattr(self, name)[:used_nodes] = old[name][:used_nodes]
        for name in ("block_visits", "block_value"):
            getattr(self, name)[:used_blocks] = old[name][:used_blocks]
        self.counts[:] = old["counts"]
        rebuild_index(self.keys, self.index, used_nodes)


class TeamJointTable:
    """`JointTable` for a team: rows `width` columns wide; a node holds its first agent's
    block (`node_block`), and an arm of a block below the last agent's owns the next
    agent's block (`block_child`), so a joint action is one arm a level.

    `capacity` nodes and `agents` times as many blocks; `arms` = n + 4.
    """

    def __init__(self, arms: int, width: int, agents: int, capacity: int = 4096) -> None:
        self.arms = arms
        self.width = width
        self.agents = agents
        self._allocate(max(int(capacity), 64))

    def _allocate(self, capacity: int) -> None:
        a = self.arms
        blocks = self.agents * capacity
        self.capacity = capacity
        self.keys = np.zeros((capacity, self.width), dtype=np.int64)  # [N, width]
        self.node_visits = np.zeros(capacity, dtype=np.int64)  # [N]
        self.prior = np.zeros((capacity, self.agents), dtype=np.int64)  # [N, agents] the rule's
        self.node_block = np.full(capacity, NONE, dtype=np.int64)  # [N] the first agent's block
        self.block_visits = np.zeros((blocks, a), dtype=np.int64)  # [B, A]
        self.block_value = np.zeros((blocks, a), dtype=np.float64)  # [B, A] sums of returns
        self.block_child = np.full((blocks, a), NONE, dtype=np.int64)  # [B, A] next agent's
        size = 1 << (4 * capacity - 1).bit_length()  # a power of two >= 4 capacity
        self.index = np.full(size, NONE, dtype=np.int64)  # hash set of node ids
        self.counts = np.zeros(2, dtype=np.int64)

    def clear(self) -> None:
        self.counts[:] = 0
        self.index[:] = NONE

    @property
    def n_nodes(self) -> int:
        return int(self.counts[C_NODES])

    @property
    def n_blocks(self) -> int:
        return int(self.counts[C_BLOCKS])

    def free(self) -> int:
        """How many nodes can still be made, each with a block an agent."""
        blocks_left = self.agents * self.capacity - self.n_blocks
        return min(self.capacity - self.n_nodes, blocks_left // self.agents)

    @property
    def nbytes(self) -> int:
        return sum(
            a.nbytes
            for a in (
                self.keys, self.node_visits, self.prior, self.node_block, self.block_visits,
                self.block_value, self.block_child, self.index,
            )
        )  # fmt: skip

    def grow(self, capacity: int, packed: int, missed: int) -> None:
        """Make room for `capacity` nodes, keeping what is stored (rehashed; `packed` and
        `missed`: the row's counter columns, which keys leave out)."""
        if capacity <= self.capacity:
            return
        old = self.__dict__.copy()
        used_nodes, used_blocks = self.n_nodes, self.n_blocks
        self._allocate(capacity)
        for name in ("keys", "node_visits", "prior", "node_block"):
            getattr(self, name)[:used_nodes] = old[name][:used_nodes]
        for name in ("block_visits", "block_value", "block_child"):
            getattr(self, name)[:used_blocks] = old[name][:used_blocks]
        self.counts[:] = old["counts"]
        rebuild_team_index(self.keys, self.index, used_nodes, packed, missed)
