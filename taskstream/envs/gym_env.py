"""The conveyor scenario as a single-agent Gymnasium env over the joint action."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
from gymnasium import spaces

from .core import (
    RENDER_MODES,
    EpisodeCore,
    check_render_mode,
    make_config,
    observation_space,
    start_state,
)


class ConveyorEnv(gym.Env):
    """A human and a robot unload boxes from a belt (docs/scenario.md), a joint action a step.

    ## Description

    Boxes enter the belt at cell n-1 and move one cell left each step; a box still
    at cell 0 falls off. The agent chooses, each step, what the robot and the human
    do; the human tires and drifts towards cell `lr_bias`, the robot's moves err,
    and a robot that ends where the human ends is sent home. The rules are those of
    `taskstream.conveyor.kernel`, which this env calls and does not copy.

    ## Action Space

    `MultiDiscrete([n + 4, n + 4])`: (robot action, human action), each one of

    | index | action | effect |
    |---|---|---|
    | 0 .. n-1 | goto_i | move to pickup location i (with the agent's own noise) |
    | n | pickup | take the box at the agent's cell, if any and hands are free |
    | n+1 | goto_drop | move to the drop-off |
    | n+2 | putdown | deliver the box held, if at the drop-off |
    | n+3 | rest | the human recovers tiredness; the robot stays (or both go to the rest location) |

    Every action is always legal; one whose precondition fails does nothing.
    Action names (`("goto_2", "rest")`) are accepted too. `info["action_mask"]` is
    a pair of int8 masks (robot, human) of the actions that would do what they are
    named for (`taskstream.conveyor.masks`), usable as
    `env.action_space.sample(mask=info["action_mask"])`.

    ## Observation Space

    A `Dict` holding the whole state; positions are location indices (cells
    0..n-1, drop-off n, human's home n+1, robot's home n+2, and the shared rest
    location n+3 under rules that have one: L = n + 4 then, else n + 3):

    | key | space | meaning |
    |---|---|---|
    | belt | MultiBinary(n) | 1 where a box is; cell 0 is where boxes leave |
    | human_has_box | Discrete(2) | the human holds a box |
    | human_lr_bias | Discrete(n) | the cell the human drifts towards (fixed) |
    | human_pos | Discrete(L) | the human's location (never n+2) |
    | human_tiredness | Box(0, max_tiredness, (1,)) float64 | P(fail) = it / failure_divisor |
    | human_time_since_rest | Discrete(horizon + 1) | steps since the last rest |
    | missed | Discrete(horizon + 1) | boxes lost off the belt |
    | packed | Discrete(horizon + 1) | boxes delivered |
    | robot_has_box | Discrete(2) | the robot holds a box |
    | robot_pos | Discrete(L) | the robot's location (never n+1) |
    | time_step | Discrete(horizon + 1) | steps taken so far |

    ## Rewards

    docs/scenario.md's: r_t = -step_cost + delivery_reward * packed_t / t (defaults -1 and
    10), t counted from 1, so the sum over an episode is the paper's score.

    ## Starting State

    Both agents at their homes, empty-handed, the human rested (tiredness 0), the
    belt empty, counters 0; or the state `reset(options={"state": ...})` gives, in
    the JSON shape of `ConveyorState.to_dict()` (or a `ConveyorState`), validated:
    a bad one is a ValueError naming the field. `reset` also draws the episode's
    arrivals; step t + 1 uses the arrival bit of step t + 1 whatever the start.

    ## Episode End

    No terminal state: `terminated` is always False. The episode is truncated
    after `horizon` steps (default 30); step again only after `reset`.

    ## Arguments

    `gymnasium.make("taskstream/Conveyor-v0", render_mode=None, arrivals="bernoulli",
    **fields)`: `fields` are `ConveyorConfig`'s (n, lr_bias, p_arrival, horizon,
    max_tiredness, ...); `arrivals` is "bernoulli" (Bernoulli(p_arrival) draws),
    "paper" (docs/scenario.md's fixed sequence), a 0/1 string or list, or an arrival source.
    `render_mode` "ansi" gives the ASCII picture, "rgb_array" a drawn frame
    (uint8 [128, 32 n, 3]).

    ## Randomness

    Every draw comes from `self.np_random`: at reset the arrival bits (horizon
    uniforms for Bernoulli arrivals), then four uniforms a step whatever the
    actions, exactly as `ConveyorModel.step` draws them.

    ## Version History

    * v0: first version.
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 4}

    def __init__(
        self, render_mode: str | None = None, *, arrivals="bernoulli", **fields: Any
    ) -> None:
        self.render_mode = check_render_mode(render_mode)
        self.config = make_config(fields)
        self.core = EpisodeCore(self.config, arrivals)
        n = self.config.n
        self.action_space = spaces.MultiDiscrete([n + 4, n + 4])
        self.observation_space = observation_space(self.config)

    @property
    def conveyor_state(self):
        """The current `ConveyorState` (what the allocators read)."""
        return self.core.state

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode: at the scenario's start, or at `options["state"]`."""
        start = start_state(options, self.config)
        super().reset(seed=seed)
        self.core.reset(self.np_random, start)
        return self.core.observation(), self._info()

    def step(self, action):
        try:
            robot, human = action
        except (TypeError, ValueError):
            raise ValueError(
                f"action: got {action!r}; allowed: a pair (robot, human) of action indices "
                f"0 .. {self.config.n + 3} or names"
            ) from None
        reward, events = self.core.step(robot, human, self.np_random)
        info = self._info()
        info.update(vars(events))
        return self.core.observation(), reward, False, self.core.done, info

    def render(self):
        if self.render_mode is None:
            gym.logger.warn(
                "render() called without a render_mode; make the env with "
                'render_mode="ansi" or "rgb_array"'
            )
        return self.core.render(self.render_mode)

    def _info(self) -> dict:
        robot_mask, human_mask = self.core.masks()
        return {"action_mask": (robot_mask.copy(), human_mask.copy())}
