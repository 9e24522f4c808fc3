"""`ConveyorModel`: the friendly face of the compiled rules.

It validates and converts at the boundary (names to indices, `ConveyorState` to
the kernel's int64 row) and calls the kernel; it holds no rule of its own.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from . import kernel
from .actions import action_index, action_name, action_names
from .config import ConveyorConfig
from .layout import STATE_SIZE
from .render import render
from .state import ConveyorState, decode, encode, validate_state
from .team import agent_names
from .team_state import TeamState, decode_team, encode_team, own_configs, validate_team_state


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


@dataclass(frozen=True)
class TeamStepInfo:
    """What happened in one step of any team (a pair's included): each tuple holds one
    entry a human (`human_*`, in order) or a robot (`robot_*`)."""

    human_picked: tuple[bool, ...]
    robot_picked: tuple[bool, ...]
    human_delivered: tuple[bool, ...]
    robot_delivered: tuple[bool, ...]
    human_rested: tuple[bool, ...]
    """The human's rest took effect (docs/scenario.md, "A team", fatigue)."""
    human_failed: tuple[bool, ...]
    human_yielded: tuple[bool, ...]
    robot_yielded: tuple[bool, ...]
    box_lost: bool
    arrived: bool

    @property
    def collisions(self) -> int:
        """The step's conflicts: one a yielding agent."""
        return sum(self.human_yielded) + sum(self.robot_yielded)

    @property
    def delivered(self) -> int:
        return sum(self.human_delivered) + sum(self.robot_delivered)

    @classmethod
    def from_events(cls, events: int, humans: int, robots: int) -> TeamStepInfo:
        """Decode the kernel's event mask: a team's per-agent bits (`kernel.EV_AGENT`), or
        for a pair, whose step sets none, the pair's bits (its human never yields)."""
        events = int(events)
        if humans + robots == 2:
            one = StepInfo.from_events(events)
            return cls(
                human_picked=(one.human_picked,),
                robot_picked=(one.robot_picked,),
                human_delivered=(one.human_delivered,),
                robot_delivered=(one.robot_delivered,),
                human_rested=(one.human_rested,),
                human_failed=(one.human_failed,),
                human_yielded=(False,),
                robot_yielded=(one.collision,),
                box_lost=one.box_lost,
                arrived=one.arrived,
            )

        def bits(offset: int, agents: range) -> tuple[bool, ...]:
            at = kernel.EV_AGENT + offset
            return tuple(bool(events >> (at + kernel.EV_AGENT_BITS * a) & 1) for a in agents)

        hs, rs = range(humans), range(humans, humans + robots)
        return cls(
            human_picked=bits(kernel.AG_PICKUP, hs),
            robot_picked=bits(kernel.AG_PICKUP, rs),
            human_delivered=bits(kernel.AG_PUTDOWN, hs),
            robot_delivered=bits(kernel.AG_PUTDOWN, rs),
            human_rested=bits(kernel.AG_RESTED, hs),
            human_failed=bits(kernel.AG_FAILED, hs),
            human_yielded=bits(kernel.AG_YIELDED, hs),
            robot_yielded=bits(kernel.AG_YIELDED, rs),
            box_lost=bool(events & kernel.EV_BOX_LOST),
            arrived=bool(events & kernel.EV_ARRIVAL),
        )


class ConveyorModel:
    """The conveyor-belt MDP of docs/scenario.md for one configuration."""

    def __init__(self, config: ConveyorConfig | None = None) -> None:
        self.config = config if config is not None else ConveyorConfig()
        self.params = self.config.params()
        self.humans = self.config.humans
        self.robots = self.config.robots
        self.is_pair = self.config.is_pair
        self.agent_names = agent_names(self.humans, self.robots)
        """The agents in the joint action's order: robots first, then humans."""
        self._owns = own_configs(self.config)
        """Each human's own configuration, which its state is checked under."""
        self._team_kernel = self.config.has_team_block
        """Whether `transitions` and `step` take the team's path: a team, or a pair whose
        agents have traits of their own (the pair's sampler reads the scenario's)."""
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

    def encode(self, state: ConveyorState | TeamState) -> np.ndarray:
        """Validate `state` against this configuration and return the kernel's row (a
        pair's model takes a `ConveyorState` or a `TeamState` of one and one)."""
        if isinstance(state, ConveyorState) and self.is_pair:
            validate_state(state, self._owns[0])
            return encode(state, self.n)
        if not isinstance(state, TeamState):
            raise ValueError(
                f"state: got {type(state).__name__}; allowed: a TeamState (this model is a "
                f"team of {self.humans} humans and {self.robots} robots)"
            )
        validate_team_state(state, self.config, self._owns)
        return encode_team(state, self.config)

    def decode(self, row: np.ndarray) -> ConveyorState | TeamState:
        """The friendly state of a kernel row: a pair's `ConveyorState`, a team's `TeamState`."""
        if self.is_pair:
            return decode(row, self.n, fractions=self.fractions, regime=self.regime)
        return decode_team(row, self.config)

    def state_from_dict(self, data: dict) -> ConveyorState | TeamState:
        if self.is_pair:
            return ConveyorState.from_dict(data, self._owns[0])
        return TeamState.from_dict(data, self.config)

    # --- the MDP ---------------------------------------------------------------------
    def initial_state(self) -> ConveyorState | TeamState:
        """The start state (docs/scenario.md, "The start"): a `TeamState` for a team."""
        if not self.is_pair:
            return TeamState.initial(self.config)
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
        self._refuse_a_team("transitions", "team_transitions")
        if self._team_kernel:
            return self.team_transitions(state, (robot_action, human_action), arrival)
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
        self._refuse_a_team("step", "team_step")
        _check_rng(rng)
        if self._team_kernel:
            after, reward, events = self._team_step(
                state, (robot_action, human_action), rng, arrival
            )
            return after, reward, StepInfo.from_events(events)
        s = self.encode(state)
        out = np.empty_like(s)
        ra, ha = self.action_index(robot_action), self.action_index(human_action)
        events = kernel.sample_step(s, out, ra, ha, self.params, rng, _arrival_code(arrival))
        return (
            self.decode(out),
            kernel.step_reward(out, self.params),
            StepInfo.from_events(events),
        )

    # --- any team, the pair's included ------------------------------------------------
    def team_transitions(
        self, state: ConveyorState | TeamState, actions, arrival: int | None = None
    ) -> list[tuple[float, ConveyorState | TeamState, float]]:
        """`transitions` for any team: `actions` lists every agent's action in the joint
        action's order (robots first, then humans), or maps every agent's name to its
        action. The next states are of `state`'s kind; for a pair, exactly `transitions`."""
        packed = self.joint_action(actions)
        s = self.encode(state)
        size = self._most_outcomes(packed)
        states = np.empty((size, s.shape[0]), dtype=np.int64)
        probs = np.empty(size, dtype=np.float64)
        events = np.empty(size, dtype=np.int64)
        count = kernel.enumerate_team_outcomes(
            s, packed, self.params, _arrival_code(arrival), states, probs, events, True
        )
        k = kernel.step_constants(self.params)
        return [
            (
                float(probs[m]),
                self.decode_as(state, states[m]),
                float(kernel.team_step_reward(states[m], self.params, k)),
            )
            for m in range(count)
        ]

    def team_step(
        self,
        state: ConveyorState | TeamState,
        actions,
        rng: np.random.Generator,
        arrival: int | None = None,
    ) -> tuple[ConveyorState | TeamState, float, TeamStepInfo]:
        """`step` for any team (2K + M + 1 uniforms a step); `actions` as in
        `team_transitions`. For a pair, the state and reward of `step` with the same draws."""
        _check_rng(rng)
        after, reward, events = self._team_step(state, actions, rng, arrival)
        return after, reward, TeamStepInfo.from_events(events, self.humans, self.robots)

    def joint_action(self, actions) -> int:
        """A joint action as the kernel takes it: every agent's action index packed in the
        kernel's order, humans then robots (`kernel.agent_value`)."""
        names = self.agent_names
        if isinstance(actions, Mapping):
            missing = [a for a in names if a not in actions]
            unknown = sorted(str(a) for a in actions if a not in names)
            if missing or unknown:
                raise ValueError(
                    f"actions: missing {missing}, unknown {unknown}; allowed: every agent "
                    f"once by name ({', '.join(names)})"
                )
            given = [actions[a] for a in names]
        elif isinstance(actions, Sequence) and not isinstance(actions, str):
            if len(actions) != len(names):
                raise ValueError(
                    f"actions: got {len(actions)} actions; allowed: {len(names)}, one an "
                    f"agent in the order {', '.join(names)}"
                )
            given = list(actions)
        else:
            raise ValueError(
                f"actions: got {actions!r}; allowed: a sequence of {len(names)} actions in the "
                f"order {', '.join(names)}, or a mapping from those names to actions"
            )
        indices = {}
        for name, action in zip(names, given, strict=True):
            try:
                indices[name] = self.action_index(action)
            except ValueError as error:
                raise ValueError(f"{name}: {error}") from None
        kernel_order = [f"human_{i}" for i in range(self.humans)]
        kernel_order += [f"robot_{j}" for j in range(self.robots)]
        return sum(indices[a] << (kernel.AGENT_BITS * at) for at, a in enumerate(kernel_order))

    def agent_actions(self, packed: int) -> tuple[int, ...]:
        """A packed joint action (`joint_action`) unpacked: every agent's action index in
        the joint action's order, robots first, then humans."""
        humans = [int(kernel.agent_value(packed, i)) for i in range(self.humans)]
        robots = [int(kernel.agent_value(packed, self.humans + j)) for j in range(self.robots)]
        return tuple(robots + humans)

    def _team_step(self, state, actions, rng, arrival):
        packed = self.joint_action(actions)
        s = self.encode(state)
        out = np.empty_like(s)
        events = kernel.team_step_called(s, out, packed, self.params, rng, _arrival_code(arrival))
        k = kernel.step_constants(self.params)
        return (
            self.decode_as(state, out),
            float(kernel.team_step_reward(out, self.params, k)),
            events,
        )

    def decode_as(self, state, row: np.ndarray):
        """`row` as a state of `state`'s kind (a pair's model may be handed either)."""
        if isinstance(state, TeamState):
            return decode_team(row, self.config)
        return self.decode(row)

    def _most_outcomes(self, packed: int) -> int:
        """A bound on a step's successors for this joint action: a human's goto lands
        between its target and its drift cell or fails, a robot's goto on three cells;
        times the arrival and the regime's switch. (`kernel.max_team_outcomes` bounds every
        joint action, which for four humans on a long belt is too many rows to hold.)"""
        most = 4
        for i in range(self.humans):
            action = int(kernel.agent_value(packed, i))
            lands = abs(action - self.config.human_of(i).lr_bias) + 1 if action < self.n else 1
            most *= lands + 1
        for j in range(self.robots):
            most *= 3 if int(kernel.agent_value(packed, self.humans + j)) < self.n else 1
        return most

    def _refuse_a_team(self, method: str, instead: str) -> None:
        if not self.is_pair:
            raise ValueError(
                f"{method}: this model is a team of {self.humans} humans and {self.robots} "
                f"robots; allowed: a pair's model (use {instead}(state, actions) for a team)"
            )

    def render(self, state: ConveyorState) -> str:
        return render(state, show_rest=self.config.robot_uses_rest)


def _check_rng(rng) -> None:
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng: got {type(rng).__name__}; allowed: a numpy.random.Generator")


def _arrival_code(arrival: int | None) -> int:
    if arrival is None:
        return kernel.ARRIVAL_RANDOM
    if arrival in (0, 1) and not isinstance(arrival, float):
        return int(arrival)
    raise ValueError(f"arrival: got {arrival!r}; allowed: None (random), 0 or 1")
