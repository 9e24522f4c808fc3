"""Run any registered allocator through the Gymnasium env.

    python examples/gym_allocator.py --allocator heuristic --n 5 --episodes 10

The allocator reads the env's `ConveyorState` (`env.unwrapped.conveyor_state`)
and its joint action goes in as the env's MultiDiscrete action (robot, human).
Needs `pip install "taskstream[gym]"`.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import taskstream as ts
from taskstream.envs import ENV_ID  # importing taskstream.envs registers ENV_ID


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--allocator", default="heuristic", choices=ts.registered_names())
    parser.add_argument("--n", type=int, default=5)
    parser.add_argument("--horizon", type=int, default=30)
    parser.add_argument("--arrivals", default="bernoulli", help="bernoulli, paper or 0/1 bits")
    parser.add_argument("--episodes", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--render", action="store_true", help="print every step's picture")
    args = parser.parse_args(argv)

    env = gym.make(
        ENV_ID,
        n=args.n,
        horizon=args.horizon,
        arrivals=args.arrivals,
        render_mode="ansi" if args.render else None,
    )
    model = ts.ConveyorModel(env.unwrapped.config)
    allocator = ts.make_allocator(args.allocator, model, seed=args.seed)
    totals = []
    for episode in range(args.episodes):
        seed = args.seed + episode
        obs, info = env.reset(seed=seed)
        allocator.reset(seed)
        total, truncated, terminated = 0.0, False, False
        while not (terminated or truncated):
            robot, human = allocator.act(env.unwrapped.conveyor_state)
            action = np.array([model.action_index(robot), model.action_index(human)])
            obs, reward, terminated, truncated, info = env.step(action)
            total += reward
            if args.render:
                print(env.render(), end="\n\n")
        totals.append(total)
        print(
            f"episode {episode} (seed {seed}): total reward {total:.2f}, "
            f"packed {obs['packed']}, missed {obs['missed']}"
        )
    print(f"{args.allocator}: mean total reward {np.mean(totals):.2f} over {args.episodes}")
    env.close()


if __name__ == "__main__":
    main()
