"""Steps per second of the Gymnasium and PettingZoo envs under random joint actions.

The hidden-human envs run with the prior of every lr_bias cell times three fatigue
rates (3 n types), with and without the exact belief in info.

python benchmarks/envs_step.py --steps 30000
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

from taskstream.envs import (
    ENV_ID,
    HIDDEN_ENV_ID,
    ConveyorEnv,
    ConveyorHiddenEnv,
    ConveyorHiddenParallelEnv,
    ConveyorParallelEnv,
)

PRIOR = {"lr_bias": "cells", "fatigue_rate": [0.1, 0.2, 0.4]}


def _gym_rate(env, actions) -> float:
    env.reset(seed=0)
    tic = time.perf_counter()
    for action in actions:
        if env.step(action)[3]:
            env.reset()
    return len(actions) / (time.perf_counter() - tic)


def _parallel_rate(env, actions) -> float:
    env.reset(seed=0)
    tic = time.perf_counter()
    for robot, human in actions:
        env.step({"robot": int(robot), "human": int(human)})
        if not env.agents:
            env.reset()
    return len(actions) / (time.perf_counter() - tic)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=30000)
    parser.add_argument("--n", type=int, default=5)
    args = parser.parse_args()
    actions = np.random.default_rng(0).integers(args.n + 4, size=(args.steps, 2))
    n = args.n
    _gym_rate(ConveyorHiddenEnv(n=n, prior=PRIOR, belief=True), actions[:100])  # compile first
    hidden = {"n": n, "prior": PRIOR}
    rows = [
        ("ConveyorEnv, unwrapped", _gym_rate(ConveyorEnv(n=n), actions)),
        ("gymnasium.make (checker wrappers)", _gym_rate(gym.make(ENV_ID, n=n), actions)),
        ("ConveyorParallelEnv", _parallel_rate(ConveyorParallelEnv(n=n), actions)),
        ("ConveyorHiddenEnv, unwrapped", _gym_rate(ConveyorHiddenEnv(**hidden), actions)),
        (
            "ConveyorHiddenEnv, belief=True",
            _gym_rate(ConveyorHiddenEnv(**hidden, belief=True), actions),
        ),
        (
            "gymnasium.make (hidden)",
            _gym_rate(gym.make(HIDDEN_ENV_ID, **hidden), actions),
        ),
        ("ConveyorHiddenParallelEnv", _parallel_rate(ConveyorHiddenParallelEnv(**hidden), actions)),
    ]
    for label, rate in rows:
        print(f"{label:<36}{rate:>10,.0f} steps/s")


if __name__ == "__main__":
    main()
