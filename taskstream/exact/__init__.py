"""Exact dynamic programming for the conveyor scenario: the optimum, exact policy
evaluation, and the clairvoyant bound (docs/optimal.md)."""

from .allocator import OptimalAllocator
from .solve import (
    ALLOCATORS,
    MAX_TABLE_STATES,
    Solution,
    cached_solve,
    check_size,
    default_sequence,
    estimated_table_states,
    exact_values,
    optimality_gap,
    solve,
)
from .space import StateSpace, build_space

__all__ = [
    "OptimalAllocator",
    "ALLOCATORS",
    "MAX_TABLE_STATES",
    "Solution",
    "StateSpace",
    "build_space",
    "cached_solve",
    "check_size",
    "default_sequence",
    "estimated_table_states",
    "exact_values",
    "optimality_gap",
    "solve",
]
