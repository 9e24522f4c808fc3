"""The episode both environments wrap: a state row stepped by the compiled kernel.

`EpisodeCore` holds the kernel's int64 state row, the episode's arrival bits and
the spaces; it has no rule of its own (each step is one `kernel.sample_step`, the
reward is `kernel.step_reward`, the masks are `conveyor.masks`). The Gymnasium and
PettingZoo envs differ only in how they hand actions in and results out.

Randomness: `reset(rng)` draws the episode's arrival bits from `rng` (for
Bernoulli arrivals, `horizon` uniforms at once; a fixed sequence draws nothing),
then every step draws four uniforms from the same `rng`. So an env reset with
seed s follows exactly `ConveyorModel.step` driven by `np.random.default_rng(s)`
after `source.draw(horizon, rng)`.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from gymnasium import spaces

from ..conveyor import ConveyorConfig, ConveyorModel, ConveyorState, StepInfo, kernel
from ..conveyor.arrivals import make_arrivals
from ..conveyor.layout import (
    BELT,
    HUMAN_HAS_BOX,
    HUMAN_POS,
    HUMAN_TIME_SINCE_REST,
    MISSED,
    PACKED,
    ROBOT_HAS_BOX,
    ROBOT_POS,
    TIME_STEP,
    get_tiredness,
)
from ..conveyor.masks import action_masks
from ..conveyor.state import validate_state
from ..conveyor.team import require_pair
from .frame import draw_frame

RENDER_MODES = ("ansi", "rgb_array")
#: The keys `reset(options=...)` accepts.
RESET_OPTIONS = ("state",)
#: The global state vector's fields, in order (the observation's keys; the belt's n bits).
STATE_KEYS = (
    "belt",
    "human_pos",
    "human_has_box",
    "human_tiredness",
    "human_time_since_rest",
    "human_lr_bias",
    "robot_pos",
    "robot_has_box",
    "packed",
    "missed",
    "time_step",
)


def make_config(fields: dict) -> ConveyorConfig:
    """The scenario from an env's keyword arguments (`preset="boxpusher"` starts from the
    authors' rules); an unknown one is a ValueError."""
    fields = dict(fields)
    preset = fields.pop("preset", None)
    if preset is not None:
        return ConveyorConfig.preset(preset, **fields)
    return ConveyorConfig.from_dict(fields)


def observation_space(config: ConveyorConfig) -> spaces.Dict:
    """The whole docs/scenario.md state as a Dict space (keys documented in docs/envs.md).

    Positions use the kernel's location indices (cells 0..n-1, drop n, human home
    n+1, robot home n+2, and the shared rest location n+3 under rules that have it).
    Counters are bounded by the horizon: each grows by at most
    one a step from 0.
    """
    n, horizon = config.n, config.horizon
    return spaces.Dict(
        {
            "belt": spaces.MultiBinary(n),
            "human_has_box": spaces.Discrete(2),
            "human_lr_bias": spaces.Discrete(n),
            "human_pos": spaces.Discrete(config.n_locations),
            "human_tiredness": spaces.Box(0.0, config.max_tiredness, shape=(1,), dtype=np.float64),
            "human_time_since_rest": spaces.Discrete(horizon + 1),
            "missed": spaces.Discrete(horizon + 1),
            "packed": spaces.Discrete(horizon + 1),
            "robot_has_box": spaces.Discrete(2),
            "robot_pos": spaces.Discrete(config.n_locations),
            "time_step": spaces.Discrete(horizon + 1),
        }
    )


def state_space(config: ConveyorConfig) -> spaces.Box:
    """The global state as one float64 vector [n + 10], the fields of STATE_KEYS in order.

    Each entry's bounds are those of its observation space, so the two never disagree.
    """
    lows: list[float] = []
    highs: list[float] = []
    observed = observation_space(config)
    for key in STATE_KEYS:
        space = observed[key]
        if isinstance(space, spaces.MultiBinary):
            lows += [0.0] * int(np.prod(space.n))
            highs += [1.0] * int(np.prod(space.n))
        elif isinstance(space, spaces.Discrete):
            lows.append(float(space.start))
            highs.append(float(space.start + space.n - 1))
        else:
            lows += space.low.ravel().tolist()
            highs += space.high.ravel().tolist()
    return spaces.Box(np.array(lows), np.array(highs), dtype=np.float64)


def start_state(
    options, config: ConveyorConfig, ignored: tuple[str, ...] = ()
) -> ConveyorState | None:
    """The state `reset(options=...)` asks for, validated; None for the scenario's start.

    `options["state"]` is a state's JSON object (`ConveyorState.to_dict()`) or a
    `ConveyorState`. A bad one is a ValueError naming the field; so is a key other
    than "state", unless it is one of `ignored`.
    """
    data = state_option(
        options, ignored, "a state as ConveyorState.to_dict() gives it, or a ConveyorState"
    )
    if data is None:
        return None
    try:
        if isinstance(data, ConveyorState):
            validate_state(data, config)
            state = data
        else:
            state = ConveyorState.from_dict(data, config)
        held = int(state.human.has_box) + int(state.robot.has_box)
        seen = state.packed + state.missed + sum(state.belt) + held
        rests = [("human", state.human.time_since_rest)]
        check_within_horizon(state.time_step, config.horizon, rests, seen)
    except ValueError as err:
        raise ValueError(f"options['state']: {err}") from None
    return state


def check_within_horizon(time_step: int, horizon: int, rests, seen: int) -> None:
    """A start state must leave a step to take and be reachable in its time_step steps,
    so that every later observation stays inside the observation space. `rests` lists
    (field, a human's time_since_rest); `seen` counts the boxes packed, missed, on the
    belt and held."""
    t = time_step
    if t >= horizon:
        raise ValueError(
            f"time_step: got {t}; allowed: 0 .. {horizon - 1} (a step must remain before "
            f"the horizon, {horizon})"
        )
    for field, since in rests:
        if since > t:
            raise ValueError(
                f"{field}.time_since_rest: got {since}; allowed: 0 .. time_step ({t}), as "
                "it grows by at most one a step"
            )
    if seen > t:
        raise ValueError(
            f"packed + missed + boxes on the belt + boxes held: got {seen}; allowed: at most "
            f"time_step ({t}), as at most one box arrives a step"
        )


class EpisodeCore:
    """One configuration's episode: reset, step, observe, draw."""

    def __init__(self, config: ConveyorConfig, arrivals) -> None:
        require_pair(config, "the environment")  # its spaces are a pair's yet
        self.model = ConveyorModel(config)
        self.config = config
        self.n = config.n
        self.horizon = config.horizon
        self.source = make_arrivals(arrivals, config.p_arrival)
        self.source.check_horizon(self.horizon)  # a stream shorter than the horizon: ValueError
        self.params = self.model.params
        self.row = self.model.encode(self.model.initial_state())
        self._next = np.empty_like(self.row)
        self.arrival_bits = np.zeros(self.horizon, dtype=np.int64)
        self.joint: tuple[int, int] | None = None
        """The last step's (robot, human) action indices; None before the first step."""

    def reset(self, rng: np.random.Generator, start: ConveyorState | None = None) -> None:
        """Draw the episode's arrival bits, then start from `start` (default: the
        scenario's initial state); step t + 1 uses bit t whatever the start."""
        self.arrival_bits = self.source.draw(self.horizon, rng)
        self.joint = None
        self.row = self.model.encode(self.model.initial_state() if start is None else start)

    @property
    def time_step(self) -> int:
        return int(self.row[TIME_STEP])

    @property
    def done(self) -> bool:
        return self.time_step >= self.horizon

    def step(self, robot_action, human_action, rng: np.random.Generator) -> tuple[float, StepInfo]:
        """One kernel step; actions are indices or names. Returns (reward, what happened)."""
        if self.done:
            raise RuntimeError(
                f"the episode ended at its horizon ({self.horizon} steps); call reset() first"
            )
        ra = self.model.action_index(robot_action)
        ha = self.model.action_index(human_action)
        arrival = int(self.arrival_bits[self.time_step])
        events = kernel.sample_step(self.row, self._next, ra, ha, self.params, rng, arrival)
        self.row, self._next = self._next, self.row
        self.joint = (ra, ha)
        return float(kernel.step_reward(self.row, self.params)), StepInfo.from_events(events)

    @property
    def state(self) -> ConveyorState:
        return self.model.decode(self.row)

    def observation(self) -> dict:
        """What the agents see: here the whole state (a subclass may hide part of it)."""
        return self.state_observation()

    def state_observation(self) -> dict:
        """The whole state as the observation Dict, fresh (no array is shared between calls)."""
        s = self.row
        return {
            "belt": np.array([(s[BELT] >> j) & 1 for j in range(self.n)], dtype=np.int8),
            "human_has_box": np.int64(s[HUMAN_HAS_BOX]),
            "human_lr_bias": np.int64(self.config.lr_bias),
            "human_pos": np.int64(s[HUMAN_POS]),
            "human_tiredness": np.array([get_tiredness(s)], dtype=np.float64),
            "human_time_since_rest": np.int64(s[HUMAN_TIME_SINCE_REST]),
            "missed": np.int64(s[MISSED]),
            "packed": np.int64(s[PACKED]),
            "robot_has_box": np.int64(s[ROBOT_HAS_BOX]),
            "robot_pos": np.int64(s[ROBOT_POS]),
            "time_step": np.int64(s[TIME_STEP]),
        }

    def global_state(self) -> np.ndarray:
        """The current state as the float64 vector of `state_space` (STATE_KEYS in order)."""
        observed = self.state_observation()
        return np.concatenate(
            [np.asarray(observed[key], dtype=np.float64).ravel() for key in STATE_KEYS]
        )

    def masks(self) -> np.ndarray:
        """int8 [2, n + 4]: row 0 the robot's useful actions, row 1 the human's."""
        return action_masks(self.row, self.params)

    def render(self, mode: str | None):
        if mode == "ansi":
            return self.model.render(self.state)
        if mode == "rgb_array":
            return draw_frame(self.state, self.config.max_tiredness, self.config.robot_uses_rest)
        return None


def state_option(options, ignored: tuple[str, ...], what: str):
    """`options["state"]` of `reset(options=...)`, or None; `options` must be None or a
    mapping whose keys are "state" or among `ignored` (`what`: the state's forms)."""
    if options is None:
        return None
    if not isinstance(options, Mapping):
        raise ValueError(f"options: got {options!r}; allowed: None or a dict with key 'state'")
    unknown = sorted(set(options) - set(RESET_OPTIONS) - set(ignored), key=str)
    if unknown:
        raise ValueError(
            f"options: unknown key(s) {', '.join(map(repr, unknown))}; allowed: 'state' ({what})"
        )
    return options.get("state")


def check_render_mode(render_mode: str | None, modes: tuple[str, ...] = RENDER_MODES) -> str | None:
    if render_mode is not None and render_mode not in modes:
        raise ValueError(
            f"render_mode: got {render_mode!r}; allowed: None, {', '.join(map(repr, modes))}"
        )
    return render_mode
