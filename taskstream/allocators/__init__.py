"""Allocators: the interface, and the paper's random, greedy and heuristic policies."""

from .base import Allocator, AllocatorLike
from .heuristic import GreedyAllocator, HeuristicAllocator
from .registry import allocator_options, make_allocator, register, registered_names
from .uniform import RandomAllocator

register("random", RandomAllocator)
register("greedy", GreedyAllocator)
register("heuristic", HeuristicAllocator)

__all__ = [
    "Allocator",
    "AllocatorLike",
    "GreedyAllocator",
    "HeuristicAllocator",
    "RandomAllocator",
    "allocator_options",
    "make_allocator",
    "register",
    "registered_names",
]
