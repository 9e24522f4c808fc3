"""Steps per second of the Gymnasium and PettingZoo envs under random joint actions.

python benchmarks/envs_step.py --steps 30000
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

from taskstream.envs import ENV_ID, ConveyorEnv, ConveyorParallelEnv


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
    _gym_rate(ConveyorEnv(n=args.n), actions[:100])  # compile the kernel first
    rows = [
        ("ConveyorEnv, unwrapped", _gym_rate(ConveyorEnv(n=args.n), actions)),
        ("gymnasium.make (checker wrappers)", _gym_rate(gym.make(ENV_ID, n=args.n), actions)),
        ("ConveyorParallelEnv", _parallel_rate(ConveyorParallelEnv(n=args.n), actions)),
    ]
    for label, rate in rows:
        print(f"{label:<36}{rate:>10,.0f} steps/s")


if __name__ == "__main__":
    main()
