"""Exact dynamic programming for the conveyor scenario: the optimum, exact policy
evaluation, and the clairvoyant bound (docs/optimal.md)."""

from .allocator import OptimalAllocator
from .clairvoyant import RELAXATIONS, ClairvoyantBound, bound_values, clairvoyant_bound
from .solve import (
    ALLOCATORS,
    MAX_SOLVE_BYTES,
    Solution,
    cached_solve,
    check_size,
    default_sequence,
    estimated_bytes,
    estimated_table_states,
    exact_values,
    optimality_gap,
    solve,
)
from .space import StateSpace, build_space

__all__ = [
    "OptimalAllocator",
    "RELAXATIONS",
    "ClairvoyantBound",
    "bound_values",
    "clairvoyant_bound",
    "ALLOCATORS",
    "MAX_SOLVE_BYTES",
    "Solution",
    "StateSpace",
    "build_space",
    "cached_solve",
    "check_size",
    "default_sequence",
    "estimated_bytes",
    "estimated_table_states",
    "exact_values",
    "optimality_gap",
    "solve",
]
