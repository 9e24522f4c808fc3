"""The conveyor scenario with a hidden human, as a PettingZoo ParallelEnv."""

from __future__ import annotations

from typing import Any

from gymnasium import spaces

from .hidden_core import HiddenEpisodeCore, hidden_observation_space
from .parallel_env import AGENTS, ConveyorParallelEnv


class ConveyorHiddenParallelEnv(ConveyorParallelEnv):
    """`ConveyorParallelEnv` whose human is a type drawn from a prior at each reset.

    Each agent's `"observation"` is `ConveyorHiddenEnv`'s (the state without the
    human's tiredness and lr_bias, plus the last joint action and `human_no_effect`);
    `"action_mask"` is as before. Each agent's info holds the hidden part for
    evaluation (`type_index`, `traits`, `human_tiredness`, with `belief=True` the
    posterior `belief`), after a step also the events. `state()` stays the whole
    true state (centralised training is given what evaluation is). Keyword
    arguments: `prior` (a `TraitPrior` or its table), `belief`, and those of
    `ConveyorParallelEnv`; draws as `ConveyorHiddenEnv`'s, so both give the same
    type and trajectory for a seed.
    """

    metadata = {**ConveyorParallelEnv.metadata, "name": "taskstream_conveyor_hidden_v0"}

    def __init__(
        self,
        render_mode: str | None = None,
        *,
        prior=None,
        belief: bool = False,
        arrivals="bernoulli",
        **fields: Any,
    ) -> None:
        super().__init__(render_mode, arrivals=arrivals, **fields)
        self.core = HiddenEpisodeCore(self.config, prior, arrivals, belief)
        self.prior = self.core.prior
        observed = hidden_observation_space(self.config)
        mask = spaces.MultiBinary(self.config.n + 4)
        self._observation_spaces = {
            agent: spaces.Dict({"action_mask": mask, "observation": observed}) for agent in AGENTS
        }

    @property
    def observation(self):
        """The current observation as a `taskstream.hidden.Observation`."""
        return self.core.seen

    def reset(self, seed: int | None = None, options: dict | None = None):
        observations, _ = super().reset(seed, options)
        return observations, {agent: self.core.hidden_info() for agent in AGENTS}

    def step(self, actions: dict):
        observations, rewards, terminations, truncations, infos = super().step(actions)
        for info in infos.values():
            info.update(self.core.hidden_info())
        return observations, rewards, terminations, truncations, infos
