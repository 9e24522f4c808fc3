"""Allocators for the service's tests, reachable by import path ("tests.service.helpers:...").

Each plays a team too (`teams = True`): it sends every agent to the drop-off, which for
a pair is (goto_drop, goto_drop)."""

from __future__ import annotations

import time

from taskstream.allocators import Allocator

#: The time steps RecordingAllocator saw, in the order it saw them.
SEEN: list[int] = []


def every_agent_to_drop(model) -> tuple[str, ...]:
    """One action an agent, in the joint action's order."""
    return ("goto_drop",) * len(model.agent_names)


class SlowAllocator(Allocator):
    """Waits `seconds` before answering (a search that overruns a deadline)."""

    teams = True

    def __init__(self, model, seed=None, *, seconds: float = 0.3) -> None:
        self.seconds = seconds
        super().__init__(model, seed)

    def act(self, state):
        time.sleep(self.seconds)
        return every_agent_to_drop(self.model)


class RecordingAllocator(Allocator):
    """Notes each state's time step, after a pause, so that queued requests overlap."""

    teams = True

    def __init__(self, model, seed=None, *, seconds: float = 0.02) -> None:
        self.seconds = seconds
        super().__init__(model, seed)

    def act(self, state):
        time.sleep(self.seconds)
        SEEN.append(state.time_step)
        return every_agent_to_drop(self.model)


class FailingAllocator(Allocator):
    """Raises on every decision (an allocator's own bug)."""

    teams = True

    def act(self, state):
        raise RuntimeError("broken on purpose")


class PairAnswerAllocator(Allocator):
    """Says it plays a team but answers every state with a pair's joint action."""

    teams = True

    def act(self, state):
        return "goto_drop", "goto_drop"
