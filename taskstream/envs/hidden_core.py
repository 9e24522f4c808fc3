"""The hidden-human episode: `EpisodeCore` with the human's type drawn at each reset.

The human's traits come from a `TraitPrior`; `reset(rng)` draws one type with
`prior.draw` (one uniform, before the arrivals), and the episode then steps on that
type's model, so the kernel, the reward and the masks are the plain core's. What the
agents see is `taskstream.hidden.Observation`'s view of the state: the plain
observation without the human's tiredness and lr_bias, plus the joint action just
taken and `human_no_effect`. The hidden part (the type, its traits, the tiredness) goes
to `hidden_info()`, for evaluation; with `belief=True` also the exact posterior over
the types (`BeliefFilter`), fed the same observations.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from ..conveyor import ConveyorConfig, ConveyorState
from ..hidden import BeliefFilter, Observation, TraitPrior
from .core import EpisodeCore, observation_space

#: The plain observation's keys the hidden env leaves out: the tiredness the fatigue
#: rate implies, and lr_bias, a trait (a fixed one is in `env.config`).
HIDDEN_KEYS = ("human_lr_bias", "human_tiredness")
#: The value of `last_robot_action` / `last_human_action` before the first step.
NO_ACTION = -1
PRIOR_EXAMPLE = "{'lr_bias': 'cells', 'fatigue_rate': [0.1, 0.2, 0.4]}"


def make_prior(prior, config: ConveyorConfig) -> TraitPrior:
    """The env's prior, a `TraitPrior` or its TOML table, checked against `config`; a bad
    one is one ValueError line naming `prior` (or `prior.<trait>`)."""
    if isinstance(prior, TraitPrior):
        table = prior.to_spec()
    elif isinstance(prior, dict):
        table = prior
    else:
        raise ValueError(
            f"prior: got {prior!r}; allowed: a TraitPrior or its table of trait = values, "
            f"e.g. {PRIOR_EXAMPLE}"
        )
    try:
        checked = TraitPrior.from_table(table, config)
    except ValueError as err:
        message = str(err)
        if message.startswith("hidden"):
            message = "prior" + message[len("hidden") :]
        raise ValueError(message) from None
    return prior if isinstance(prior, TraitPrior) else checked


def hidden_observation_space(config: ConveyorConfig) -> spaces.Dict:
    """The plain observation space without `HIDDEN_KEYS`, plus the last joint action
    (an action index, or NO_ACTION at the start) and `human_no_effect`."""
    last = spaces.Discrete(config.n + 5, start=NO_ACTION)
    kept = {k: v for k, v in observation_space(config).items() if k not in HIDDEN_KEYS}
    return spaces.Dict(
        {
            **kept,
            "human_no_effect": spaces.Discrete(2),
            "last_human_action": last,
            "last_robot_action": last,
        }
    )


class HiddenEpisodeCore(EpisodeCore):
    """An episode whose human is a type drawn from `prior` at each reset."""

    def __init__(self, config: ConveyorConfig, prior, arrivals, belief: bool = False) -> None:
        if not isinstance(belief, bool):
            raise ValueError(
                f"belief: got {belief!r}; allowed: True (info['belief'], the exact posterior "
                "over the types) or False"
            )
        super().__init__(config, arrivals)
        self.scenario = config
        """The scenario as configured; `config` and `model` become the drawn type's."""
        self.prior = make_prior(prior, config)
        self.types = self.prior.types()
        self.models = self.prior.type_models(config)
        self.filter = BeliefFilter(self.prior, config) if belief else None
        self.type_index: int | None = None
        self.seen: Observation | None = None
        """What the robot has seen at the current step, as `taskstream.hidden.Observation`."""
        self._state: ConveyorState | None = None

    def reset(self, rng: np.random.Generator, start: ConveyorState | None = None) -> None:
        """Draw the human's type (one uniform), then the arrivals, and start the episode."""
        if start is not None:
            raise ValueError(
                "options['state']: the hidden env starts every episode at the scenario's "
                "start, as the human's tiredness follows from its drawn type; allowed: None"
            )
        k, _ = self.prior.draw(self.scenario, rng)
        self.type_index = k
        self.model = self.models[k]
        self.params = self.model.params
        self.config = self.model.config
        super().reset(rng)
        self._state = self.state
        self.seen = Observation.from_state(self.model, self._state)
        if self.filter is not None:
            self.filter.reset(self.seen)

    def step(self, robot_action, human_action, rng: np.random.Generator):
        reward, events = super().step(robot_action, human_action, rng)
        previous, self._state = self._state, self.state
        self.seen = Observation.from_state(self.model, self._state, previous, self.joint)
        if self.filter is not None:
            self.filter.update(self.seen)
        return reward, events

    def observation(self) -> dict:
        """The plain observation without `HIDDEN_KEYS`, with the last joint action and
        whether the human's action visibly did nothing."""
        observed = self.state_observation()
        for key in HIDDEN_KEYS:
            del observed[key]
        robot, human = (NO_ACTION, NO_ACTION) if self.joint is None else self.joint
        observed["last_robot_action"] = np.int64(robot)
        observed["last_human_action"] = np.int64(human)
        observed["human_no_effect"] = np.int64(self.seen.human_no_effect)
        return observed

    def hidden_info(self) -> dict:
        """The hidden part, for evaluation: the type's index and traits, the true
        tiredness (and muscle fractions), and with a filter the posterior over the types."""
        human = self._state.human
        info = {
            "type_index": self.type_index,
            "traits": dict(self.types[self.type_index]),
            "human_tiredness": human.tiredness,
        }
        if self.model.fractions:
            info["human_active"] = human.active
            info["human_fatigued"] = human.fatigued
        if self.filter is not None:
            info["belief"] = self.filter.probabilities.copy()
        return info
