"""MCTS for a team: its iterations a second and its decisions at a time budget, against
fifo on paired trials, for teams from 1 + 1 to 3 + 3 (docs/teams.md).

    python benchmarks/team_search.py [--n 9] [--trials 20] [--budget 0.1]

A team has (n + 4)^(humans + robots) joint actions; the search is the widened one of
experiments/teams.toml (widening 0.7, exploration 1.5, heuristic rollouts), given
`--budget` seconds a decision. Each row: the team, its joint actions, the search's
iterations a second (mean over decisions), its mean total reward and fifo's (± the
95% half-width), and the paired difference.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from taskstream.allocators import make_allocator
from taskstream.conveyor import ConveyorConfig, ConveyorModel
from taskstream.episode import run_episode

TEAMS = ((1, 1), (2, 1), (1, 2), (2, 2), (3, 3))
SEARCH = dict(rollout="heuristic", widening=0.7, exploration=1.5)


def _half(values) -> float:
    return 1.96 * np.std(values, ddof=1) / np.sqrt(len(values))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=9)
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--budget", type=float, default=0.1, help="seconds a decision")
    parser.add_argument("--teams", nargs="*", default=None, help="teams as KxM (default: all)")
    args = parser.parse_args()
    teams = TEAMS if not args.teams else [tuple(map(int, t.split("x"))) for t in args.teams]
    print(f"n = {args.n}, {args.trials} paired trials, mcts at {args.budget} s a decision")
    print("| team | joint actions | iterations/s | mcts | fifo | mcts - fifo |")
    print("|---|---|---|---|---|---|")
    for humans, robots in teams:
        config = ConveyorConfig(n=args.n, humans=humans, robots=robots)  # 1 + 1: the pair's
        model = ConveyorModel(config)
        search = make_allocator("mcts", model, seed=0, time_limit=args.budget, **SEARCH)
        fifo = make_allocator("fifo", model, seed=0)
        ours, theirs, rates = [], [], []
        for seed in range(args.trials):
            tic = time.perf_counter()
            search.reset(seed)
            ours.append(run_episode(model, search, seed=seed).total_reward)
            rates.append(search.iterations_done / (time.perf_counter() - tic))
            theirs.append(run_episode(model, fifo, seed=seed).total_reward)
        diff = np.subtract(ours, theirs)
        print(
            f"| {humans} + {robots} | {model.n_actions ** (humans + robots):,} | "
            f"{np.mean(rates):,.0f} | {np.mean(ours):.1f} ± {_half(ours):.1f} | "
            f"{np.mean(theirs):.1f} ± {_half(theirs):.1f} | "
            f"{diff.mean():+.1f} ± {_half(diff):.1f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
