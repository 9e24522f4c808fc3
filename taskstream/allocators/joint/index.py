"""The transposition table's index, compiled: a node's key hashed and looked up in an
open-addressing hash set of node ids (`JointTable.index`, -1: empty, at most half full).

A key is a state row with `packed` and `missed` left out (`table.py` says why); a key
of what the robot sees (the hidden human, `KEYS_SEEN`) also leaves out the hidden
columns, so a key stored with them zeroed hashes alike either way.
"""

import numpy as np
from numba import njit

from ...conveyor.layout import MISSED, PACKED, STATE_SIZE, belt_column
from ...hidden.observation import is_hidden

NONE = -1  # an empty slot, and "no node"

_HASH_PRIME = np.int64(1099511628211)
_HASH_START = np.int64(1469598103934665603)


@njit(cache=True, inline="always")
def _hash(row):
    return key_hash(row, False)


@njit(cache=True, inline="always")
def key_hash(row, seen):
    """The key's hash; `seen`: of what the robot sees, the hidden columns counted as 0
    (so a key stored with them zeroed hashes alike either way, as `rebuild_index` needs)."""
    h = _HASH_START
    for i in range(STATE_SIZE):
        if i != PACKED and i != MISSED:
            h = (h ^ (0 if seen and is_hidden(i) else row[i])) * _HASH_PRIME
            h ^= h >> 31
    return h


@njit(cache=True, inline="always")
def _same_key(keys, node, row, seen):
    for i in range(STATE_SIZE):
        if i != PACKED and i != MISSED and not (seen and is_hidden(i)) and keys[node, i] != row[i]:
            return False
    return True


@njit(cache=True)
def rebuild_index(keys, index, n_nodes):
    """Refill the hash set `index` with nodes 0 .. n_nodes - 1."""
    index[:] = NONE
    mask = index.shape[0] - 1
    for node in range(n_nodes):
        slot = _hash(keys[node]) & mask  # a KEYS_SEEN key is stored with its hidden part 0
        while index[slot] != NONE:
            slot = (slot + 1) & mask
        index[slot] = node


@njit(cache=True, inline="always")
def find_node(keys, index, row, seen):
    """(node id or NONE, the slot where it is or would go); `seen`: by what the robot
    sees of `row`."""
    mask = index.shape[0] - 1
    slot = key_hash(row, seen) & mask
    while index[slot] != NONE:
        if _same_key(keys, index[slot], row, seen):
            return index[slot], slot
        slot = (slot + 1) & mask
    return NONE, slot


# A team's rows (any width): the same keys, hash and probing, the counters at the
# columns the caller names (`layout.belt_column` + 1 and + 2).


@njit(cache=True, inline="always")
def counter_columns(k):
    """A team's packed and missed columns (of `constants.step_constants` `k`), which a key
    leaves out."""
    g = belt_column(k.humans, k.robots)
    return g + 1, g + 2


@njit(cache=True, inline="always")
def _team_hash(row, packed, missed):
    h = _HASH_START
    for i in range(row.shape[0]):
        if i != packed and i != missed:
            h = (h ^ row[i]) * _HASH_PRIME
            h ^= h >> 31
    return h


@njit(cache=True, inline="always")
def _same_team_key(keys, node, row, packed, missed):
    for i in range(row.shape[0]):
        if i != packed and i != missed and keys[node, i] != row[i]:
            return False
    return True


@njit(cache=True)
def find_team_node(keys, index, row, packed, missed):
    """(node id or NONE, the slot where it is or would go) of a team's row."""
    mask = index.shape[0] - 1
    slot = _team_hash(row, packed, missed) & mask
    while index[slot] != NONE:
        if _same_team_key(keys, index[slot], row, packed, missed):
            return index[slot], slot
        slot = (slot + 1) & mask
    return NONE, slot


@njit(cache=True)
def rebuild_team_index(keys, index, n_nodes, packed, missed):
    """Refill the hash set `index` with nodes 0 .. n_nodes - 1."""
    index[:] = NONE
    mask = index.shape[0] - 1
    for node in range(n_nodes):
        slot = _team_hash(keys[node], packed, missed) & mask
        while index[slot] != NONE:
            slot = (slot + 1) & mask
        index[slot] = node
