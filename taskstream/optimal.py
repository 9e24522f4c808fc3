"""`taskstream.optimal`: the exact dynamic programming of `taskstream.exact`, by its
issue's name. See docs/optimal.md."""

from .exact import (
    MAX_TABLE_STATES,
    OptimalAllocator,
    Solution,
    check_size,
    estimated_table_states,
    exact_values,
    optimality_gap,
    solve,
)

__all__ = [
    "MAX_TABLE_STATES",
    "OptimalAllocator",
    "Solution",
    "check_size",
    "estimated_table_states",
    "exact_values",
    "optimality_gap",
    "solve",
]
