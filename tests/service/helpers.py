"""Allocators for the service's tests, reachable by import path ("tests.service.helpers:...")."""

from __future__ import annotations

import time

from taskstream.allocators import Allocator

#: The time steps RecordingAllocator saw, in the order it saw them.
SEEN: list[int] = []


class SlowAllocator(Allocator):
    """Waits `seconds` before answering (a search that overruns a deadline)."""

    def __init__(self, model, seed=None, *, seconds: float = 0.3) -> None:
        self.seconds = seconds
        super().__init__(model, seed)

    def act(self, state):
        time.sleep(self.seconds)
        return "goto_drop", "goto_drop"


class RecordingAllocator(Allocator):
    """Notes each state's time step, after a pause, so that queued requests overlap."""

    def __init__(self, model, seed=None, *, seconds: float = 0.02) -> None:
        self.seconds = seconds
        super().__init__(model, seed)

    def act(self, state):
        time.sleep(self.seconds)
        SEEN.append(state.time_step)
        return "goto_drop", "goto_drop"


class FailingAllocator(Allocator):
    """Raises on every decision (an allocator's own bug)."""

    def act(self, state):
        raise RuntimeError("broken on purpose")
