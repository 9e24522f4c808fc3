"""A team's episode, which the team environments wrap (docs/envs.md, "A team").

`TeamEpisodeCore` is `EpisodeCore` for any team: the kernel's team row stepped by
`kernel.sample_team_step`, rewarded by `kernel.team_step_reward`, masked by
`masks.team_action_mask`; it has no rule of its own. Agents are in the joint action's
order, robots first, then humans (`ConveyorModel.agent_names`).

Randomness: `reset(rng)` draws the episode's arrival bits from `rng`, then every step
draws 2 uniforms a human, 1 a robot and 1 for the arrival from the same `rng`, so an
episode reset with seed s follows `ConveyorModel.team_step` driven by
`np.random.default_rng(s)` after `source.draw(horizon, rng)`.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from ..conveyor import ConveyorConfig, ConveyorModel, TeamState, kernel
from ..conveyor.arrivals import make_arrivals
from ..conveyor.layout import (
    AT_HAS_BOX,
    AT_POS,
    AT_TIME_SINCE_REST,
    AT_TIREDNESS,
    belt_column,
    get_real,
    human_column,
    robot_column,
)
from ..conveyor.masks import team_action_mask
from ..conveyor.model import TeamStepInfo
from ..conveyor.team_state import decode_team
from .core import check_within_horizon, state_option

#: What a team's env draws: text (the pair's frames are a pair's).
TEAM_RENDER_MODES = ("ansi",)


def team_locations(config: ConveyorConfig) -> int:
    """Location indices a team's agent can hold: cells, the drop-off, every home and the
    rest location (docs/scenario.md, "A team", locations)."""
    return config.n + 2 + config.humans + config.robots


def team_observation_space(config: ConveyorConfig) -> spaces.Dict:
    """A team's whole state as a Dict space: one entry an agent in each per-agent array
    (robots in order, humans in order), positions as the kernel's location indices."""
    n, horizon, humans, robots = config.n, config.horizon, config.humans, config.robots
    places = team_locations(config)
    most_tired = max(config.human_of(i).max_tiredness for i in range(humans))
    return spaces.Dict(
        {
            "belt": spaces.MultiBinary(n),
            "human_has_box": spaces.MultiBinary(humans),
            "human_lr_bias": spaces.MultiDiscrete([n] * humans),
            "human_pos": spaces.MultiDiscrete([places] * humans),
            "human_tiredness": spaces.Box(0.0, most_tired, shape=(humans,), dtype=np.float64),
            "human_time_since_rest": spaces.MultiDiscrete([horizon + 1] * humans),
            "missed": spaces.Discrete(horizon + 1),
            "packed": spaces.Discrete(horizon + 1),
            "robot_has_box": spaces.MultiBinary(robots),
            "robot_pos": spaces.MultiDiscrete([places] * robots),
            "time_step": spaces.Discrete(horizon + 1),
        }
    )


def team_start_state(
    options, config: ConveyorConfig, ignored: tuple[str, ...] = ()
) -> TeamState | None:
    """The state `reset(options=...)` asks for, checked; None for the scenario's start.
    `options["state"]` is a `TeamState` or its JSON object."""
    data = state_option(options, ignored, "a TeamState, or its JSON object")
    if data is None:
        return None
    try:
        state = data if isinstance(data, TeamState) else TeamState.from_dict(data, config)
        ConveyorModel(config).encode(state)  # checked against the team's rules
        held = sum(int(a.has_box) for a in state.humans + state.robots)
        seen = state.packed + state.missed + sum(state.belt) + held
        rests = [(f"humans[{i}]", h.time_since_rest) for i, h in enumerate(state.humans)]
        check_within_horizon(state.time_step, config.horizon, rests, seen)
    except ValueError as err:
        raise ValueError(f"options['state']: {err}") from None
    return state


class TeamEpisodeCore:
    """One team configuration's episode: reset, step, observe, mask, draw."""

    def __init__(self, config: ConveyorConfig, arrivals) -> None:
        self.model = ConveyorModel(config)
        self.config = config
        self.n = config.n
        self.horizon = config.horizon
        self.agents = self.model.agent_names
        self.source = make_arrivals(arrivals, config.p_arrival)
        self.source.check_horizon(self.horizon)
        self.params = self.model.params
        self._k = kernel.step_constants(self.params)
        self._time = belt_column(config.humans, config.robots) + 3
        self.row = self.model.encode(TeamState.initial(config))
        self._next = np.empty_like(self.row)
        self.arrival_bits = np.zeros(self.horizon, dtype=np.int64)
        self._biases = np.array(
            [config.human_of(i).lr_bias for i in range(config.humans)], dtype=np.int64
        )

    def reset(self, rng: np.random.Generator, start: TeamState | None = None) -> None:
        self.arrival_bits = self.source.draw(self.horizon, rng)
        self.row = self.model.encode(TeamState.initial(self.config) if start is None else start)

    @property
    def time_step(self) -> int:
        return int(self.row[self._time])

    @property
    def done(self) -> bool:
        return self.time_step >= self.horizon

    def step(self, actions, rng: np.random.Generator) -> tuple[float, TeamStepInfo]:
        """One kernel step; `actions` one an agent in `agents`' order (indices or names),
        or a mapping from agent names. Returns (reward, what happened)."""
        if self.done:
            raise RuntimeError(
                f"the episode ended at its horizon ({self.horizon} steps); call reset() first"
            )
        if isinstance(actions, np.ndarray):
            actions = actions.tolist()
        try:
            packed = self.model.joint_action(actions)
        except ValueError as err:
            raise ValueError(f"action: {err}") from None
        arrival = int(self.arrival_bits[self.time_step])
        events = kernel.team_step_called(self.row, self._next, packed, self.params, rng, arrival)
        self.row, self._next = self._next, self.row
        reward = float(kernel.team_step_reward(self.row, self.params, self._k))
        return reward, TeamStepInfo.from_events(events, self.config.humans, self.config.robots)

    @property
    def state(self) -> TeamState:
        return decode_team(self.row, self.config)

    def observation(self) -> dict:
        """The whole state as the observation Dict, fresh (no array shared between calls)."""
        s, humans, robots = self.row, self.config.humans, self.config.robots
        h = [human_column(humans, i) for i in range(humans)]
        r = [robot_column(humans, j) for j in range(robots)]
        g = belt_column(humans, robots)
        return {
            "belt": np.array([(s[g] >> j) & 1 for j in range(self.n)], dtype=np.int8),
            "human_has_box": np.array([s[c + AT_HAS_BOX] for c in h], dtype=np.int8),
            "human_lr_bias": self._biases.copy(),
            "human_pos": np.array([s[c + AT_POS] for c in h], dtype=np.int64),
            "human_tiredness": np.array([get_real(s, c + AT_TIREDNESS) for c in h]),
            "human_time_since_rest": np.array([s[c + AT_TIME_SINCE_REST] for c in h]),
            "missed": np.int64(s[g + 2]),
            "packed": np.int64(s[g + 1]),
            "robot_has_box": np.array([s[c + AT_HAS_BOX] for c in r], dtype=np.int8),
            "robot_pos": np.array([s[c + AT_POS] for c in r], dtype=np.int64),
            "time_step": np.int64(s[g + 3]),
        }

    def masks(self) -> np.ndarray:
        """int8 [agents, n + 4]: each agent's useful actions (`conveyor.masks`), in order."""
        out = np.empty((len(self.agents), self.n + 4), dtype=np.int8)
        return team_action_mask(self.row, self.params, out)

    def render(self, mode: str | None):
        if mode == "ansi":
            return render_team(self.state)
        return None


def render_team(state: TeamState) -> str:
    """A team's state as text: the belt (# a box, cell 0 first) and where each agent is."""
    belt = "".join("#" if b else "." for b in state.belt)
    agents = [("robot", j, r) for j, r in enumerate(state.robots)]
    agents += [("human", i, h) for i, h in enumerate(state.humans)]
    places = []
    for kind, i, agent in agents:
        text = f"{kind}_{i}@{agent.pos}" + ("+box" if agent.has_box else "")
        if kind == "human":
            text += f" (tired {agent.tiredness:g})"
        places.append(text)
    return (
        f"t={state.time_step} packed={state.packed} missed={state.missed} belt {belt}\n"
        + "\n".join(places)
        + "\n"
    )
