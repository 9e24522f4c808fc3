"""The conveyor scenario with a hidden human, as a single-agent Gymnasium env."""

from __future__ import annotations

from typing import Any

from .gym_env import ConveyorEnv
from .hidden_core import HiddenEpisodeCore, hidden_observation_space


class ConveyorHiddenEnv(ConveyorEnv):
    """`ConveyorEnv` whose human's traits are drawn at each reset and kept from the agent.

    ## Description

    The conveyor of `ConveyorEnv` (docs/scenario.md), but the human is one type of a
    prior over its traits (`taskstream.hidden.TraitPrior`: a grid of values with
    weights, e.g. every lr_bias cell times three fatigue rates). `reset` draws the
    type; every step runs on that type's model.

    ## Action Space

    `ConveyorEnv`'s: `MultiDiscrete([n + 4, n + 4])`, (robot, human), names accepted.

    ## Observation Space

    `ConveyorEnv`'s Dict without `human_tiredness` and `human_lr_bias` (what the
    traits are and imply), plus

    | key | space | meaning |
    |---|---|---|
    | last_robot_action | Discrete(n + 5, start=-1) | the robot's last action; -1 at the start |
    | last_human_action | Discrete(n + 5, start=-1) | the human's, likewise |
    | human_no_effect | Discrete(2) | the human's last action visibly did nothing |

    `env.unwrapped.observation` is the same as a `taskstream.hidden.Observation`,
    what an `ObservingAllocator`'s `act` takes.

    ## Info

    For evaluation, never for the agent: `type_index` (the drawn type, an index into
    `env.unwrapped.prior.types()`), `traits` ({trait: value}), `human_tiredness`
    (and `human_active`, `human_fatigued` under the three-compartment human), with
    `belief=True` also `belief` (float64 [K], the exact posterior over the types
    from `taskstream.hidden.BeliefFilter`); and `ConveyorEnv`'s `action_mask` and,
    after a step, its events.

    ## Rewards, Episode End

    `ConveyorEnv`'s. Every episode starts at the scenario's start:
    `reset(options={"state": ...})` is a ValueError here (the tiredness of a given
    state would contradict the drawn type's).

    ## Arguments

    `gymnasium.make("taskstream/ConveyorHidden-v0", prior=..., belief=False,
    render_mode=None, arrivals="bernoulli", **fields)`: `prior` a `TraitPrior` or its
    TOML table (`{"lr_bias": "cells", "fatigue_rate": [0.1, 0.2, 0.4]}`), the other
    arguments as for `ConveyorEnv`. The renders show the true state.

    ## Randomness

    All from `self.np_random`: at reset the type (one uniform, `prior.draw`), then
    the arrival bits, then four uniforms a step, as in `ConveyorEnv`.

    ## Version History

    * v0: first version.
    """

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
        self.observation_space = hidden_observation_space(self.config)

    @property
    def observation(self):
        """The current observation as a `taskstream.hidden.Observation`."""
        return self.core.seen

    def _info(self) -> dict:
        info = super()._info()
        info.update(self.core.hidden_info())
        return info
