"""Pieces the experiment tests share: a tiny experiment file, a slow allocator (importable
as 'exp_helpers:SlowHeuristic' by the workers, which inherit sys.path), row comparison."""

from __future__ import annotations

import textwrap
import time

from taskstream.allocators import HeuristicAllocator, ObservingAllocator
from taskstream.hidden import Observation

#: Three allocators, two scenarios (one of them naming a subset), horizon 5, 3 trials.
SMALL = textwrap.dedent(
    """\
    [experiment]
    name = "small"
    seed = 11
    trials = 3

    [[allocator]]
    label = "Random"
    name = "random"
    paper = "random"

    [[allocator]]
    label = "Greedy"
    name = "greedy"
    paper = "greedy"

    [[allocator]]
    label = "Heuristic"
    name = "heuristic"
    options = { rest_threshold = 2.5 }

    [[scenario]]
    name = "n5"
    arrivals = "paper"
    n = 5
    horizon = 5

    [[scenario]]
    name = "n9"
    arrivals = "bernoulli"
    n = 9
    horizon = 5
    allocators = ["Heuristic", "Greedy"]
    """
)


#: Columns that depend on the clock or the machine, not on the trial.
TIMING_COLUMNS = {"wall_seconds", "decision_seconds", "finished_at", "host"}


def comparable(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]


class SlowHeuristic(HeuristicAllocator):
    """The heuristic, waiting `delay` seconds before each decision: a run long enough to
    be killed mid-way, whose results are still the heuristic's."""

    def __init__(self, model, seed=None, *, delay: float = 0.1) -> None:
        self.delay = float(delay)
        super().__init__(model, seed)

    def act(self, state):
        time.sleep(self.delay)
        return super().act(state)


class ObservingHeuristic(ObservingAllocator):
    """Algorithm 1 on what it sees (the hidden tiredness read as 0), refusing anything but
    an observation: a hidden-human allocator small enough for the runner's tests."""

    def __init__(self, model, seed=None, *, prior=None) -> None:
        super().__init__(model, seed, prior=prior)
        self.heuristic = HeuristicAllocator(model, seed)

    def act(self, observation):
        if not isinstance(observation, Observation):
            raise TypeError(f"expected an Observation, got {type(observation).__name__}")
        return self.heuristic.act(observation.as_state(self.model))
