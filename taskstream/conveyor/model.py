"""`ConveyorModel`: the friendly face of the compiled rules.

It validates and converts at the boundary (names to indices, `ConveyorState` to
the kernel's int64 row) and calls the kernel; it holds no rule of its own.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import kernel
from .actions import action_index, action_name, action_names
from .config import ConveyorConfig
from .layout import STATE_SIZE
from .render import render
from .state import ConveyorState, decode, encode, validate_state


@dataclass(frozen=True)
class StepInfo:
    """What happened in one step."""

    human_failed: bool
    collision: bool
    human_picked: bool
    robot_picked: bool
    human_delivered: bool
    robot_delivered: bool
    box_lost: bool
    arrived: bool
    human_rested: bool
    """The human's rest took effect (it did not fail)."""

    @property
    def delivered(self) -> int:
        return int(self.human_delivered) + int(self.robot_delivered)

    @classmethod
    def from_events(cls, events: int) -> StepInfo:
        return cls(
            human_failed=bool(events & kernel.EV_HUMAN_FAILED),
            collision=bool(events & kernel.EV_COLLISION),
            human_picked=bool(events & kernel.EV_HUMAN_PICKUP),
            robot_picked=bool(events & kernel.EV_ROBOT_PICKUP),
            human_delivered=bool(events & kernel.EV_HUMAN_PUTDOWN),
            robot_delivered=bool(events & kernel.EV_ROBOT_PUTDOWN),
            box_lost=bool(events & kernel.EV_BOX_LOST),
            arrived=bool(events & kernel.EV_ARRIVAL),
            human_rested=bool(events & kernel.EV_HUMAN_RESTED),
        )


class ConveyorModel:
    """The conveyor-belt MDP of docs/scenario.md for one configuration."""

    def __init__(self, config: ConveyorConfig | None = None) -> None:
        self.config = config if config is not None else ConveyorConfig()
        _refuse_a_team(self.config)
        self.params = self.config.params()
        self.n = self.config.n
        self.n_actions = self.n + 4
        self.action_names = action_names(self.n)
        self.fractions = self.config.human.FRACTIONS
        """Whether states carry the human model's muscle fractions."""
        self.regime = self.config.has_regime
        """Whether states carry the bursty planner model's regime."""

    def __repr__(self) -> str:
        return f"ConveyorModel({self.config!r})"

    # --- conversions at the boundary -------------------------------------------------
    def action_index(self, action: str | int) -> int:
        return action_index(action, self.n)

    def action_name(self, action: str | int) -> str:
        return action_name(action, self.n)

    def encode(self, state: ConveyorState) -> np.ndarray:
        """Validate `state` against this configuration and return the kernel's row."""
        validate_state(state, self.config)
        return encode(state, self.n)

    def decode(self, row: np.ndarray) -> ConveyorState:
        return decode(row, self.n, fractions=self.fractions, regime=self.regime)

    def state_from_dict(self, data: dict) -> ConveyorState:
        return ConveyorState.from_dict(data, self.config)

    # --- the MDP ---------------------------------------------------------------------
    def initial_state(self) -> ConveyorState:
        regime = self.config.planner_arrivals.start_regime() if self.regime else None
        return ConveyorState.initial(
            self.n, self.config.start, fractions=self.fractions, regime=regime
        )

    def reward(self, next_state: ConveyorState) -> float:
        """docs/scenario.md's reward of the step that led to `next_state`."""
        c = self.config
        return -c.step_cost + c.delivery_reward * next_state.packed / next_state.time_step

    def transitions(
        self, state: ConveyorState, robot_action, human_action, arrival: int | None = None
    ) -> list[tuple[float, ConveyorState, float]]:
        """The exact distribution of one step: (probability, next_state, reward) triples.

        Equal next states are merged and the probabilities sum to 1. With `arrival`
        None a box arrives as the planner's model says (p_arrival by default); 0 or 1
        fixes it. Under the bursty model the regime's switch is drawn either way.
        """
        s = self.encode(state)
        ra, ha = self.action_index(robot_action), self.action_index(human_action)
        size = kernel.max_outcomes(self.n)
        states = np.empty((size, STATE_SIZE), dtype=np.int64)
        probs = np.empty(size, dtype=np.float64)
        events = np.empty(size, dtype=np.int64)
        count = kernel.enumerate_transitions(
            s, ra, ha, self.params, _arrival_code(arrival), states, probs, events
        )
        return [
            (float(probs[k]), self.decode(states[k]), kernel.step_reward(states[k], self.params))
            for k in range(count)
        ]

    def step(
        self,
        state: ConveyorState,
        robot_action,
        human_action,
        rng: np.random.Generator,
        arrival: int | None = None,
    ) -> tuple[ConveyorState, float, StepInfo]:
        """Sample one step with `rng` (four uniforms a step, whatever the actions)."""
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng: got {type(rng).__name__}; allowed: a numpy.random.Generator")
        s = self.encode(state)
        out = np.empty_like(s)
        ra, ha = self.action_index(robot_action), self.action_index(human_action)
        events = kernel.sample_step(s, out, ra, ha, self.params, rng, _arrival_code(arrival))
        return (
            self.decode(out),
            kernel.step_reward(out, self.params),
            StepInfo.from_events(events),
        )

    def render(self, state: ConveyorState) -> str:
        return render(state, show_rest=self.config.robot_uses_rest)


def _refuse_a_team(config: ConveyorConfig) -> None:
    """The kernel steps any team (docs/scenario.md, "A team"); the states, allocators and
    tools built on this model are a pair's still, so a team is refused here in one line
    rather than run as a pair."""
    if not config.is_pair:
        raise ValueError(
            f"humans: got {config.humans} with robots {config.robots}; allowed: 1 and 1 for "
            "now (a team's step is in the kernel; its states and allocators come next)"
        )
    if config.human_traits or config.robot_traits:
        raise ValueError(
            "human_traits: an agent's own traits are for a team; allowed for a pair: none "
            "(give the pair's human and robot their traits by the scenario's fields)"
        )


def _arrival_code(arrival: int | None) -> int:
    if arrival is None:
        return kernel.ARRIVAL_RANDOM
    if arrival in (0, 1) and not isinstance(arrival, float):
        return int(arrival)
    raise ValueError(f"arrival: got {arrival!r}; allowed: None (random), 0 or 1")
