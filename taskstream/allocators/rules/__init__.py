"""The paper's rule policies: random, greedy and Algorithm 1 (the heuristic), and the
authors' versions of both rules, as one compiled rule with a small settings vector; and
the warehouse benchmarks' first-in-first-out dispatcher for a team.

`choice.py` is the compiled rule and its settings; `heuristic.py` and `uniform.py` the
allocators that play it; `fifo.py` the dispatcher.
"""

from .choice import (
    BOXPUSHER_GREEDY,
    BOXPUSHER_HEURISTIC,
    RANDOM_CELL,
    RULE_PRESETS,
    SPEC_GREEDY,
    SPEC_HEURISTIC,
    RuleSettings,
    changed_options,
    greedy_choice,
    heuristic_choice,
    planning_rule,
    resolve_random_cell,
    rule_choice,
)
from .fifo import FifoAllocator
from .heuristic import RULE_OPTION_HELP, GreedyAllocator, HeuristicAllocator
from .uniform import RandomAllocator

__all__ = [
    "BOXPUSHER_GREEDY",
    "BOXPUSHER_HEURISTIC",
    "RANDOM_CELL",
    "RULE_OPTION_HELP",
    "RULE_PRESETS",
    "SPEC_GREEDY",
    "SPEC_HEURISTIC",
    "FifoAllocator",
    "GreedyAllocator",
    "HeuristicAllocator",
    "RandomAllocator",
    "RuleSettings",
    "changed_options",
    "greedy_choice",
    "heuristic_choice",
    "planning_rule",
    "resolve_random_cell",
    "rule_choice",
]
