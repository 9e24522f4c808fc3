"""The team's baselines at a glance: mean total reward of random, greedy, heuristic and
fifo for teams from 1 + 1 to 3 + 3, paired trials (docs/teams.md).

    python benchmarks/team_baselines.py [--n 9] [--trials 20] [--preset boxpusher]
"""

from __future__ import annotations

import argparse

import numpy as np

from taskstream.allocators import make_allocator
from taskstream.conveyor import ConveyorConfig, ConveyorModel
from taskstream.episode import run_episode

TEAMS = ((1, 1), (2, 1), (1, 2), (2, 2), (3, 3))
ALLOCATORS = ("random", "greedy", "heuristic", "fifo")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=9)
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--preset", default=None, help="a scenario preset (boxpusher)")
    args = parser.parse_args()
    print(f"n = {args.n}, {args.trials} paired trials, mean total reward ± 95% half-width")
    print("| team | " + " | ".join(ALLOCATORS) + " |")
    print("|---" * (len(ALLOCATORS) + 1) + "|")
    for humans, robots in TEAMS:
        if args.preset:
            config = ConveyorConfig.preset(args.preset, n=args.n, humans=humans, robots=robots)
        else:
            config = ConveyorConfig(n=args.n, humans=humans, robots=robots)
        model = ConveyorModel(config)
        cells = []
        for name in ALLOCATORS:
            totals = [
                run_episode(model, make_allocator(name, model, seed=s), seed=s).total_reward
                for s in range(args.trials)
            ]
            half = 1.96 * np.std(totals, ddof=1) / np.sqrt(len(totals))
            cells.append(f"{np.mean(totals):.1f} ± {half:.1f}")
        print(f"| {humans} + {robots} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
