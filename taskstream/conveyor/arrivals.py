"""Where a trial's boxes come from: Bernoulli(p) draws, or a fixed sequence.

A planner's model always assumes Bernoulli(p); only the environment a trial runs
in uses a source. A source turns (horizon, generator) into a 0/1 array, one
entry a step, step 1 first.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: docs/scenario.md's sequence: generated with p = 0.8, 26 arrivals in 30 steps.
PAPER_SEQUENCE = "111011111111110110111111111101"
#: The paper's code's list, entries 1..30 (docs/scenario.md): 25 arrivals in 30 steps.
BOXPUSHER_SEQUENCE = "111111111111111011110111011101"
#: Fixed sequences by name.
NAMED_SEQUENCES = {"paper": PAPER_SEQUENCE, "boxpusher": BOXPUSHER_SEQUENCE}


@dataclass(frozen=True)
class BernoulliArrivals:
    """A box arrives each step with probability p, drawn from the trial's generator."""

    p: float = 0.8

    def __post_init__(self) -> None:
        if not isinstance(self.p, (int, float)) or isinstance(self.p, bool) or not 0 <= self.p <= 1:
            raise ValueError(f"arrivals.p: got {self.p!r}; allowed: a number from 0 to 1")

    def draw(self, horizon: int, rng: np.random.Generator) -> np.ndarray:
        return (rng.random(horizon) < self.p).astype(np.int64)

    def describe(self) -> str:
        return f"bernoulli({self.p})"


@dataclass(frozen=True)
class FixedArrivals:
    """The same arrival bits in every trial."""

    bits: tuple[int, ...]

    def __post_init__(self) -> None:
        if not self.bits or any(b not in (0, 1) for b in self.bits):
            raise ValueError(f"arrivals: got {self.bits!r}; allowed: a non-empty sequence of 0/1")

    def draw(self, horizon: int, rng: np.random.Generator | None = None) -> np.ndarray:
        if horizon > len(self.bits):
            raise ValueError(
                f"arrivals: the fixed sequence has {len(self.bits)} steps but the horizon is "
                f"{horizon}; allowed: a sequence at least as long as the horizon"
            )
        return np.array(self.bits[:horizon], dtype=np.int64)

    def describe(self) -> str:
        text = "".join(map(str, self.bits))
        return next((name for name, bits in NAMED_SEQUENCES.items() if bits == text), text)


ArrivalSource = BernoulliArrivals | FixedArrivals


def make_arrivals(spec, p: float = 0.8) -> ArrivalSource:
    """Parse an arrival source: "paper", "boxpusher", "bernoulli", a 0/1 string or list,
    or a source.

    "bernoulli" uses `p` (the scenario's p_arrival).
    """
    if isinstance(spec, (BernoulliArrivals, FixedArrivals)):
        return spec
    if isinstance(spec, str) and spec in NAMED_SEQUENCES:
        return FixedArrivals(tuple(int(c) for c in NAMED_SEQUENCES[spec]))
    if spec == "bernoulli":
        return BernoulliArrivals(p)
    if isinstance(spec, str) and spec and set(spec) <= {"0", "1"}:
        return FixedArrivals(tuple(int(c) for c in spec))
    if (
        isinstance(spec, (list, tuple))
        and spec
        and all(b in (0, 1) and not isinstance(b, float) for b in spec)
    ):
        return FixedArrivals(tuple(int(b) for b in spec))
    raise ValueError(
        f"arrivals: got {spec!r}; allowed: 'paper', 'boxpusher', 'bernoulli', or a sequence of 0/1 "
        "(a string like '1101' or a list)"
    )
