"""A team on the conveyor as a Gymnasium env: one centralised controller acts for every
agent at once (docs/envs.md, "A team")."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .core import check_render_mode, make_config
from .team_core import (
    TEAM_RENDER_MODES,
    TeamEpisodeCore,
    team_observation_space,
    team_start_state,
)


class TeamConveyorEnv(gym.Env):
    """docs/scenario.md's conveyor with a team of `humans` and `robots` (any sizes the
    scenario allows, one and one included).

    - Action space `MultiDiscrete([n + 4] * agents)`: one action an agent in the joint
      action's order, robots first, then humans (`agent_names`); names are accepted
      too, or a mapping from agent names.
    - `action_masks()`: a bool array [agents * (n + 4)], each agent's useful actions
      (`taskstream.conveyor.masks`) one after the other, the shape sb3-contrib's
      MaskablePPO reads for a MultiDiscrete space; `info["action_mask"]` holds the same
      as one int8 array an agent.
    - Observation: the whole state as a Dict (`team_observation_space`), per-agent
      entries as arrays.
    - Reward docs/scenario.md's r_t; `terminated` always False, `truncated` after
      `horizon` steps. `info` also holds the step's `TeamStepInfo` fields.

    `reset(options={"state": ...})` starts from a given `TeamState` or its JSON. Every
    draw comes from `self.np_random` (seeded by `reset(seed=...)`), as
    `ConveyorModel.team_step` draws them. Keyword arguments: `render_mode` ("ansi"),
    `arrivals`, `preset` and the `ConveyorConfig` fields (`humans`, `robots`,
    `human_traits`, ...).
    """

    metadata = {"render_modes": list(TEAM_RENDER_MODES), "render_fps": 4}

    def __init__(
        self, render_mode: str | None = None, *, arrivals="bernoulli", **fields: Any
    ) -> None:
        self.render_mode = check_render_mode(render_mode, TEAM_RENDER_MODES)
        self.config = make_config(fields)
        self.core = TeamEpisodeCore(self.config, arrivals)
        self.agent_names = self.core.agents
        n = self.config.n
        self.action_space = spaces.MultiDiscrete([n + 4] * len(self.agent_names))
        self.observation_space = team_observation_space(self.config)

    @property
    def team_state(self):
        """The current `TeamState` (what the allocators read)."""
        return self.core.state

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        start = team_start_state(options, self.config)
        super().reset(seed=seed)
        self.core.reset(self.np_random, start)
        return self.core.observation(), self._info()

    def step(self, action):
        reward, events = self.core.step(action, self.np_random)
        info = self._info()
        info.update(vars(events))
        return self.core.observation(), reward, False, self.core.done, info

    def action_masks(self) -> np.ndarray:
        """Every agent's mask, concatenated: bool [agents * (n + 4)]."""
        return self.core.masks().astype(bool).ravel()

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; make the env with 'ansi'")
        return self.core.render(self.render_mode)

    def _info(self) -> dict:
        return {"action_mask": tuple(row.copy() for row in self.core.masks())}
