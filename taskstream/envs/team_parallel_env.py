"""A team on the conveyor as a PettingZoo ParallelEnv: `robot_0 ..` and `human_0 ..` act
at once and share one reward (docs/envs.md, "A team")."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import logger, spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv

from .core import check_render_mode, make_config
from .parallel_env import IGNORED_RESET_OPTIONS
from .team_core import (
    TEAM_RENDER_MODES,
    TeamEpisodeCore,
    team_observation_space,
    team_start_state,
)


class TeamConveyorParallelEnv(ParallelEnv):
    """Every agent of a team, by name, in the joint action's order (robots first, then
    humans); the dynamics, reward, start and end are `TeamConveyorEnv`'s.

    Each agent: action space `Discrete(n + 4)` (names accepted); observation
    `{"observation": <the whole state, TeamConveyorEnv's Dict>, "action_mask":
    MultiBinary(n + 4)}`; the team's reward; `truncations` True after `horizon` steps,
    when every agent leaves `agents`. Every draw comes from `self.np_random`, in
    `TeamConveyorEnv`'s order, so both give the same trajectory for a seed.
    """

    metadata = {
        "name": "taskstream_team_conveyor_v0",
        "render_modes": list(TEAM_RENDER_MODES),
        "render_fps": 4,
        "is_parallelizable": True,
    }

    def __init__(
        self, render_mode: str | None = None, *, arrivals="bernoulli", **fields: Any
    ) -> None:
        self.render_mode = check_render_mode(render_mode, TEAM_RENDER_MODES)
        self.config = make_config(fields)
        self.core = TeamEpisodeCore(self.config, arrivals)
        n = self.config.n
        self.possible_agents = list(self.core.agents)
        self.agents: list[str] = []
        observed = team_observation_space(self.config)
        self._observation_spaces = {
            a: spaces.Dict({"action_mask": spaces.MultiBinary(n + 4), "observation": observed})
            for a in self.possible_agents
        }
        self._action_spaces = {a: spaces.Discrete(n + 4) for a in self.possible_agents}
        self.np_random: np.random.Generator | None = None
        self.np_random_seed: int | None = None

    def observation_space(self, agent: str) -> spaces.Dict:
        return self._observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Discrete:
        return self._action_spaces[agent]

    @property
    def team_state(self):
        return self.core.state

    def reset(self, seed: int | None = None, options: dict | None = None):
        start = team_start_state(options, self.config, IGNORED_RESET_OPTIONS)
        if seed is not None or self.np_random is None:
            self.np_random, self.np_random_seed = seeding.np_random(seed)
        self.core.reset(self.np_random, start)
        self.agents = list(self.possible_agents)
        return self._observations(), {a: {} for a in self.possible_agents}

    def step(self, actions: dict):
        if not self.agents:
            raise RuntimeError("the episode has ended (no agents left); call reset() first")
        reward, events = self.core.step(actions, self.np_random)
        observations = self._observations()
        done = self.core.done
        everyone = self.possible_agents
        rewards = dict.fromkeys(everyone, reward)
        terminations = dict.fromkeys(everyone, False)
        truncations = dict.fromkeys(everyone, done)
        infos = {a: dict(vars(events)) for a in everyone}
        if done:
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def render(self):
        if self.render_mode is None:
            logger.warn("render() called without a render_mode; make the env with 'ansi'")
        return self.core.render(self.render_mode)

    def close(self) -> None:
        pass

    def _observations(self) -> dict:
        masks = self.core.masks()
        return {
            a: {"action_mask": masks[k].copy(), "observation": self.core.observation()}
            for k, a in enumerate(self.possible_agents)
        }
