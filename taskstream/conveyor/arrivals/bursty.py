"""Bursty arrivals: a two-regime Markov-modulated Bernoulli process.

The belt is either calm or busy. In step t a box arrives with the rate of the step's
regime; after the step the regime switches calm -> busy with probability `to_busy`
and busy -> calm with `to_calm`. Real cells see runs of boxes and lulls that a single
Bernoulli rate cannot produce; this is the smallest process that does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import PROCESSES, check_probability, not_a_planner_model

CALM = 0
BUSY = 1
STARTS = ("stationary", "calm", "busy")


@PROCESSES.register("bursty")
@dataclass(frozen=True)
class BurstyArrivals:
    """Arrivals at rate `calm` or `busy` by regime; the regime a two-state Markov chain."""

    calm: float
    """P(a box arrives in a calm step)."""
    busy: float
    """P(a box arrives in a busy step)."""
    to_busy: float
    """P(a calm step is followed by a busy one)."""
    to_calm: float
    """P(a busy step is followed by a calm one)."""
    start: str = "stationary"
    """The regime of step 1: "calm", "busy", or drawn from the chain's "stationary"
    distribution (so every step has the same marginal rate)."""

    TABLE_KEYS = ("calm", "busy", "to_busy", "to_calm", "start")

    def __post_init__(self) -> None:
        for name in ("calm", "busy", "to_busy", "to_calm"):
            check_probability(name, getattr(self, name))
        if self.start not in STARTS:
            raise ValueError(
                f"arrivals.start: got {self.start!r}; allowed: "
                + ", ".join(repr(s) for s in STARTS)
            )
        if self.start == "stationary" and self.to_busy + self.to_calm == 0:
            raise ValueError(
                "arrivals.start: got 'stationary' with to_busy = to_calm = 0; allowed: 'calm' "
                "or 'busy' (a chain that never switches has no single stationary distribution)"
            )

    @classmethod
    def from_table(cls, table: dict, **_) -> BurstyArrivals:
        missing = [k for k in ("calm", "busy", "to_busy", "to_calm") if k not in table]
        if missing:
            raise ValueError(
                f"arrivals: the bursty process needs {', '.join(missing)}; allowed: a table "
                "with calm, busy, to_busy, to_calm (numbers from 0 to 1) and optionally start"
            )
        return cls(**table)

    @property
    def stationary_busy(self) -> float:
        """The long-run share of busy steps, to_busy / (to_busy + to_calm)."""
        return self.to_busy / (self.to_busy + self.to_calm)

    def start_busy(self) -> float:
        """P(step 1 is busy)."""
        if self.start == "stationary":
            return self.stationary_busy
        return 1.0 if self.start == "busy" else 0.0

    @property
    def stationary_rate(self) -> float:
        """The long-run arrival rate: the regimes' rates weighted by their shares."""
        busy = self.stationary_busy
        return (1.0 - busy) * self.calm + busy * self.busy

    def draw_with_regimes(
        self, horizon: int, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray]:
        """(arrival bits, regimes), each [horizon], step 1 first (regime 0 calm, 1 busy).

        Uniforms, in order: u_0 for step 1's regime (busy iff u_0 < P(busy at start)),
        then for each step t the arrival's (a box iff u < the regime's rate) and the
        switch's (switch iff u < the regime's switching probability): 1 + 2 * horizon.
        """
        u = rng.random(1 + 2 * horizon)
        rate = (self.calm, self.busy)
        switch = (self.to_busy, self.to_calm)
        bits = np.zeros(horizon, dtype=np.int64)
        regimes = np.zeros(horizon, dtype=np.int64)
        regime = BUSY if u[0] < self.start_busy() else CALM
        for t in range(horizon):
            regimes[t] = regime
            bits[t] = u[1 + 2 * t] < rate[regime]
            if u[2 + 2 * t] < switch[regime]:
                regime = 1 - regime
        return bits, regimes

    def draw(self, horizon: int, rng: np.random.Generator, *, trial: int = 0) -> np.ndarray:
        return self.draw_with_regimes(horizon, rng)[0]

    def check_horizon(self, horizon: int) -> None:
        pass

    def describe(self) -> str:
        return (
            f"bursty(calm {self.calm}, busy {self.busy}, to_busy {self.to_busy}, "
            f"to_calm {self.to_calm}, start {self.start})"
        )

    def to_spec(self) -> dict:
        return {
            "process": "bursty",
            "calm": self.calm,
            "busy": self.busy,
            "to_busy": self.to_busy,
            "to_calm": self.to_calm,
            "start": self.start,
        }

    def start_regime(self) -> int:
        """The regime of a planner model's initial state: step 1's under start "calm" or
        "busy"; under "stationary" the more likely one (calm on a tie), since a state holds
        one regime (an episode on this very stream sets the drawn one instead)."""
        if self.start != "stationary":
            return BUSY if self.start == "busy" else CALM
        return BUSY if self.stationary_busy > 0.5 else CALM

    def long_run_rate(self) -> float:
        """The stationary rate, or the start regime's for a chain that never switches."""
        if self.to_busy + self.to_calm == 0:
            return self.busy if self.start_regime() == BUSY else self.calm
        return self.stationary_rate

    def planner_table(self) -> np.ndarray:
        """The kernel's table of the bursty planner model (slots.py): the calm and busy
        rates, then the switching probabilities to_busy and to_calm."""
        return np.array([self.calm, self.busy, self.to_busy, self.to_calm], dtype=np.float64)

    def planner_probabilities(self, horizon: int) -> np.ndarray:
        raise not_a_planner_model(
            "the bursty model has no per-step table: its rate is the state's regime's",
            "the regime's rate, `kernel.planner_arrival_p`, or `planner_table()`",
        )
