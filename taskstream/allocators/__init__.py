"""Allocators: the interface, and the paper's random, greedy and heuristic policies."""

from .base import Allocator, AllocatorLike
from .heuristic import GreedyAllocator, HeuristicAllocator
from .mcts import MctsAllocator
from .registry import allocator_options, make_allocator, register, registered_names
from .uniform import RandomAllocator

register("random", RandomAllocator)
register("greedy", GreedyAllocator)
register("heuristic", HeuristicAllocator)
register("mcts", MctsAllocator)

__all__ = [
    "Allocator",
    "AllocatorLike",
    "GreedyAllocator",
    "HeuristicAllocator",
    "MctsAllocator",
    "RandomAllocator",
    "allocator_options",
    "make_allocator",
    "register",
    "registered_names",
]
