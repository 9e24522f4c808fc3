"""Allocators: the interface, and the paper's random, greedy and heuristic policies."""

from .base import Allocator, AllocatorLike, ObservingAllocator
from .heuristic import GreedyAllocator, HeuristicAllocator
from .joint import JointAllocator
from .mcts import MctsAllocator
from .registry import (
    allocator_observes,
    allocator_option_help,
    allocator_options,
    allocator_presets,
    make_allocator,
    register,
    registered_names,
)
from .uniform import RandomAllocator

register("random", RandomAllocator)
register("greedy", GreedyAllocator)
register("heuristic", HeuristicAllocator)
register("mcts", MctsAllocator)
register("joint", JointAllocator)


def _optimal(model, seed=None, *, arrivals="bernoulli", max_bytes=None):
    """The dynamic programming policy (taskstream.exact), imported when first asked for."""
    from ..exact.allocator import OptimalAllocator

    return OptimalAllocator(model, seed, arrivals=arrivals, max_bytes=max_bytes)


_optimal.PRESETS = {"boxpusher": {}}  # the optimum of whatever rules the model has
register("optimal", _optimal)


def _pomdp_optimal(model, seed=None, *, prior=None, max_nodes=None):
    """The hidden human's POMDP optimum (taskstream.exact.hidden), imported when first
    asked for."""
    from ..exact.hidden import MAX_NODES, PomdpOptimalAllocator

    limit = MAX_NODES if max_nodes is None else max_nodes
    return PomdpOptimalAllocator(model, seed, prior=prior, max_nodes=limit)


_pomdp_optimal.observes = True  # built with prior=, acts on observations
register("pomdp-optimal", _pomdp_optimal)

__all__ = [
    "Allocator",
    "AllocatorLike",
    "GreedyAllocator",
    "HeuristicAllocator",
    "JointAllocator",
    "MctsAllocator",
    "ObservingAllocator",
    "RandomAllocator",
    "allocator_observes",
    "allocator_option_help",
    "allocator_presets",
    "allocator_options",
    "make_allocator",
    "register",
    "registered_names",
]
