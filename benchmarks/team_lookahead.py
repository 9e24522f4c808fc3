"""A team's lookahead against the team's optimum, exactly: no trial is sampled.

    python benchmarks/team_lookahead.py --n 3 --teams 1x2 2x1

For each team (every agent the scenario's traits), the exact solve gives V* (Bernoulli
arrivals); then for each of `--choices` the lookahead learns its values (seconds
printed) and `taskstream.exact.team.evaluate_policy` gives the exact expected return of
its decisions, asked once in every reachable state. The gap to V* is then the
lookahead's whole loss, and 'every' against 'in_turn' is what choosing agents in turn
costs where every joint action can still be valued.
"""

from __future__ import annotations

import argparse
import os
import time

import numba

from taskstream.allocators import make_allocator
from taskstream.conveyor import ConveyorConfig, ConveyorModel
from taskstream.exact.team import evaluate_policy, solve_team


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=3)
    parser.add_argument("--teams", nargs="*", default=["1x2", "2x1"], help="teams as KxM")
    parser.add_argument("--choices", nargs="*", default=["every", "in_turn"])
    parser.add_argument("--states", type=int, default=3000, help="learn_states")
    parser.add_argument("--parallel", action="store_true", help="the solve on numba's threads")
    args = parser.parse_args()
    os.environ.setdefault("TASKSTREAM_CACHE", "off")  # time the learning, not a kept table
    print(f"n = {args.n}; {numba.get_num_threads()} numba threads; learn_states {args.states}")
    for team in args.teams:
        humans, robots = map(int, team.split("x"))
        config = ConveyorConfig(n=args.n, humans=humans, robots=robots)
        model = ConveyorModel(config)
        tic = time.perf_counter()
        v_star = solve_team(config, None, parallel=args.parallel).values["bernoulli"]["optimal"][0]
        print(f"\n{humans} + {robots}: V* {v_star:.4f} ({time.perf_counter() - tic:.0f} s)")
        for choice in args.choices:
            tic = time.perf_counter()
            allocator = make_allocator(
                "lookahead", model, seed=0, team_choice=choice, learn_states=args.states
            )
            learnt = time.perf_counter() - tic
            print(f"  lookahead, {choice:8s} learnt in {learnt:6.1f} s", flush=True)
            tic = time.perf_counter()
            value, _ = evaluate_policy(config, allocator.search, on_rows=True)
            gap = 100 * (v_star - value) / v_star
            evaluated = time.perf_counter() - tic
            print(
                f"  lookahead, {choice:8s} exact value {value:.4f}, {gap:.2f}% below V* "
                f"(evaluated in {evaluated:.0f} s)",
                flush=True,
            )


if __name__ == "__main__":
    main()
