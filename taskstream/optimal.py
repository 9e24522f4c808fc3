"""`taskstream.optimal`: the exact dynamic programming of `taskstream.exact`, by its
issue's name. See docs/optimal.md."""

from .exact import (
    MAX_SOLVE_BYTES,
    OptimalAllocator,
    Solution,
    check_size,
    estimated_bytes,
    estimated_table_states,
    exact_values,
    optimality_gap,
    solve,
)

__all__ = [
    "MAX_SOLVE_BYTES",
    "OptimalAllocator",
    "Solution",
    "check_size",
    "estimated_bytes",
    "estimated_table_states",
    "exact_values",
    "optimality_gap",
    "solve",
]
