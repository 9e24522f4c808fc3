"""Allocators: the interface and the registry, then one subpackage per family.

- `rules/`: the paper's rule policies (random, greedy, Algorithm 1), one compiled rule;
- `mcts/`: the paper's tree search; `joint/`: the joint search made for joint allocation;
- `lookahead/`: values learnt per configuration, then an exact expectimax on them;
- `belief/`: the hidden human's planners.

`base.py` is the interface every allocator meets, `registry.py` finds them by name, and
`checks.py` and `delivery.py` are what the families share. The optimum lives in
`taskstream.exact` and is registered here lazily (allocators never import exact).
"""

from .base import Allocator, AllocatorLike, ObservingAllocator
from .belief import BeliefSearchAllocator, MostProbableAllocator, PriorMeanAllocator
from .joint import JointAllocator, OracleAllocator
from .lookahead import LookaheadAllocator
from .mcts import MctsAllocator
from .registry import (
    allocator_observes,
    allocator_option_help,
    allocator_options,
    allocator_presets,
    check_allocator,
    make_allocator,
    register,
    registered_names,
)
from .rules import FifoAllocator, GreedyAllocator, HeuristicAllocator, RandomAllocator

register("random", RandomAllocator)
register("greedy", GreedyAllocator)
register("heuristic", HeuristicAllocator)
register("fifo", FifoAllocator)
register("mcts", MctsAllocator)
register("joint", JointAllocator)
register("lookahead", LookaheadAllocator)
# The hidden human's planners (docs/hidden-human.md). The oracle is the joint search
# itself: in a hidden-human trial an allocator that does not observe sees the state.
register("oracle", OracleAllocator)
register("belief-search", BeliefSearchAllocator)
register("most-probable", MostProbableAllocator)
register("prior-mean", PriorMeanAllocator)


def _optimal(model, seed=None, *, arrivals="bernoulli", max_bytes=None):
    """The dynamic programming policy (taskstream.exact), imported when first asked for."""
    from ..exact.allocator import OptimalAllocator

    return OptimalAllocator(model, seed, arrivals=arrivals, max_bytes=max_bytes)


_optimal.PRESETS = {"boxpusher": {}}  # the optimum of whatever rules the model has
_optimal.teams = True  # a team by `exact.team.solve_team`
register("optimal", _optimal)


def _pomdp_optimal(model, seed=None, *, prior=None, max_nodes=None):
    """The hidden human's POMDP optimum (taskstream.exact.hidden), imported when first
    asked for."""
    from ..exact.hidden import MAX_NODES, PomdpOptimalAllocator

    limit = MAX_NODES if max_nodes is None else max_nodes
    return PomdpOptimalAllocator(model, seed, prior=prior, max_nodes=limit)


_pomdp_optimal.observes = True  # built with prior=, acts on observations
_pomdp_optimal.teams = False
register("pomdp-optimal", _pomdp_optimal)

__all__ = [
    "Allocator",
    "AllocatorLike",
    "BeliefSearchAllocator",
    "FifoAllocator",
    "GreedyAllocator",
    "HeuristicAllocator",
    "JointAllocator",
    "LookaheadAllocator",
    "MctsAllocator",
    "MostProbableAllocator",
    "ObservingAllocator",
    "PriorMeanAllocator",
    "RandomAllocator",
    "allocator_observes",
    "allocator_option_help",
    "allocator_presets",
    "check_allocator",
    "allocator_options",
    "make_allocator",
    "register",
    "registered_names",
]
