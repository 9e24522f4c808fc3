"""The conveyor scenario as a PettingZoo ParallelEnv: the robot and the human act at once."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import logger, spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv

from ..conveyor.masks import HUMAN, ROBOT
from .core import (
    RENDER_MODES,
    STATE_KEYS,
    EpisodeCore,
    check_render_mode,
    make_config,
    observation_space,
    start_state,
    state_space,
)

AGENTS = ("robot", "human")
#: reset() option keys accepted and ignored: PettingZoo's parallel_api_test checks that
#: reset takes options by passing {"options": 1}. Any other unknown key is a ValueError.
IGNORED_RESET_OPTIONS = ("options",)
_ROW = {"robot": ROBOT, "human": HUMAN}


class ConveyorParallelEnv(ParallelEnv):
    """Two agents, "robot" and "human", on docs/scenario.md's conveyor; one shared team reward.

    The dynamics, reward, start and end are those of `ConveyorEnv` (see its
    docstring and docs/envs.md): a step takes both agents' actions and makes one
    kernel step. Each agent:

    - action space `Discrete(n + 4)`: goto_0 .. goto_{n-1}, pickup, goto_drop,
      putdown, rest (names are accepted too);
    - observation `{"observation": <the whole state, ConveyorEnv's Dict>,
      "action_mask": MultiBinary(n + 4)}`, the mask marking the actions that would
      do what they are named for (`taskstream.conveyor.masks`; rest always);
    - reward docs/scenario.md's r_t, the same for both; `terminations` always False,
      `truncations` True after `horizon` steps, when both agents leave `agents`.

    `state()` is the global state, one float64 vector in `state_space` (a `Box`):
    the fields of `STATE_KEYS` in order, the belt's n bits first, then human_pos,
    human_has_box, human_tiredness, human_time_since_rest, human_lr_bias, robot_pos,
    robot_has_box, packed, missed, time_step (n + 10 entries, the observation's
    values). `reset(options={"state": ...})` starts from a given state, as for
    `ConveyorEnv`.

    Keyword arguments: `render_mode` ("ansi" or "rgb_array"), `arrivals` and the
    `ConveyorConfig` fields, as for `ConveyorEnv`. Every draw comes from
    `self.np_random`, seeded by `reset(seed=...)`, in the same order as
    `ConveyorEnv`'s, so both envs give the same trajectory for a seed.
    """

    metadata = {
        "name": "taskstream_conveyor_v0",
        "render_modes": list(RENDER_MODES),
        "render_fps": 4,
        "is_parallelizable": True,
    }

    def __init__(
        self, render_mode: str | None = None, *, arrivals="bernoulli", **fields: Any
    ) -> None:
        self.render_mode = check_render_mode(render_mode)
        self.config = make_config(fields)
        self.core = EpisodeCore(self.config, arrivals)
        n = self.config.n
        self.possible_agents = list(AGENTS)
        self.agents: list[str] = []
        observed = observation_space(self.config)
        self._observation_spaces = {
            agent: spaces.Dict({"action_mask": spaces.MultiBinary(n + 4), "observation": observed})
            for agent in AGENTS
        }
        self._action_spaces = {agent: spaces.Discrete(n + 4) for agent in AGENTS}
        self.state_space = state_space(self.config)
        self.state_keys = STATE_KEYS
        self.np_random: np.random.Generator | None = None
        self.np_random_seed: int | None = None

    def observation_space(self, agent: str) -> spaces.Dict:
        return self._observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Discrete:
        return self._action_spaces[agent]

    @property
    def conveyor_state(self):
        """The current `ConveyorState`."""
        return self.core.state

    def reset(self, seed: int | None = None, options: dict | None = None):
        """Start an episode, at the scenario's start or at `options["state"]`; a seed
        reseeds `np_random`, else the generator runs on."""
        start = start_state(options, self.config, IGNORED_RESET_OPTIONS)
        if seed is not None or self.np_random is None:
            self.np_random, self.np_random_seed = seeding.np_random(seed)
        self.core.reset(self.np_random, start)
        self.agents = list(AGENTS)
        return self._observations(), {agent: {} for agent in AGENTS}

    def step(self, actions: dict):
        if not self.agents:
            raise RuntimeError("the episode has ended (no agents left); call reset() first")
        missing = [agent for agent in AGENTS if agent not in actions]
        if missing:
            raise ValueError(
                f"actions: no action for {', '.join(missing)}; allowed: a dict with an action "
                f"for each of {', '.join(AGENTS)}"
            )
        reward, events = self.core.step(actions["robot"], actions["human"], self.np_random)
        observations = self._observations()
        done = self.core.done
        rewards = {agent: reward for agent in AGENTS}
        terminations = {agent: False for agent in AGENTS}
        truncations = {agent: done for agent in AGENTS}
        infos = {agent: dict(vars(events)) for agent in AGENTS}
        if done:
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def state(self) -> np.ndarray:
        """The global state: float64 [n + 10] in `state_space`, fields as `state_keys`."""
        return self.core.global_state()

    def render(self):
        if self.render_mode is None:
            logger.warn(
                "render() called without a render_mode; make the env with "
                'render_mode="ansi" or "rgb_array"'
            )
        return self.core.render(self.render_mode)

    def close(self) -> None:
        pass

    def _observations(self) -> dict:
        masks = self.core.masks()
        return {
            agent: {
                "action_mask": masks[_ROW[agent]].copy(),
                "observation": self.core.observation(),
            }
            for agent in AGENTS
        }
