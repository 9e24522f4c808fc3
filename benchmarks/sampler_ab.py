"""Sampler steps per second: the pair against another checkout, and a team against the pair.

    git worktree add --detach /tmp/old c538406
    python benchmarks/sampler_ab.py --old /tmp/old --rounds 5
    python benchmarks/sampler_ab.py --teams 1x1 3x3 --n 13

With `--old`, each round runs one process per tree (`PYTHONPATH=<tree>`), in turns (the
order flips every round), each timing the compiled pair sampler (`kernel.sample_step`,
random joint actions) at every `--n`; printed: each round's rates, the new/old ratio,
and per n the median ratio. Both trees must reach the same state after the same draws,
else the comparison stops. `--teams KxM ...` times this tree's team sampler
(`kernel.sample_team_step`) for each team at each n beside the pair's `sample_step`, in
one process, the actions drawn with `kernel.draw_below` for both.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent


def pair_worker(sizes: list[int], seconds: float) -> None:
    """Time the pair sampler of the taskstream on the path; print one JSON line."""
    import time

    import numpy as np
    from numba import njit

    import taskstream as ts
    from taskstream.conveyor import kernel

    @njit
    def steps(s, p, n_actions, count, rng):
        for _ in range(count):
            kernel.sample_step(
                s, s, rng.integers(0, n_actions), rng.integers(0, n_actions), p, rng, -1
            )
        return s

    result = {}
    for n in sizes:
        model = ts.ConveyorModel(ts.ConveyorConfig(n=n))
        start = model.encode(model.initial_state())
        check = steps(start.copy(), model.params, n + 4, 1000, np.random.default_rng(0))
        rng = np.random.default_rng(1)
        done, tic = 0, time.perf_counter()
        while time.perf_counter() - tic < seconds:
            steps(start.copy(), model.params, n + 4, 100_000, rng)
            done += 100_000
        result[n] = {"rate": done / (time.perf_counter() - tic), "check": check.tolist()}
    print(json.dumps(result))


def team_rates(teams: list[tuple[int, int]], sizes: list[int], seconds: float) -> None:
    """This tree's team sampler against its pair sampler, in one process."""
    import time

    import numpy as np
    from numba import njit

    import taskstream as ts
    from taskstream.conveyor import kernel

    @njit
    def team_steps(s, p, n_actions, agents, count, rng):
        for _ in range(count):
            actions = np.int64(0)
            for a in range(agents):
                actions |= kernel.draw_below(rng, n_actions) << (kernel.AGENT_BITS * a)
            kernel.sample_team_step(s, s, actions, p, rng, -1)
        return s

    @njit
    def pair_steps(s, p, n_actions, count, rng):
        for _ in range(count):
            robot = kernel.draw_below(rng, n_actions)
            kernel.sample_step(s, s, robot, kernel.draw_below(rng, n_actions), p, rng, -1)
        return s

    print("| n | team | steps/s | of the pair's |")
    print("|---|---|---|---|")
    for n in sizes:
        model = ts.ConveyorModel(ts.ConveyorConfig(n=n))
        start = model.encode(model.initial_state())
        pair_steps(start.copy(), model.params, n + 4, 10, np.random.default_rng(0))
        rng = np.random.default_rng(1)
        done, tic = 0, time.perf_counter()
        while time.perf_counter() - tic < seconds:
            pair_steps(start.copy(), model.params, n + 4, 50_000, rng)
            done += 50_000
        pair_rate = done / (time.perf_counter() - tic)
        print(f"| {n} | the pair (`sample_step`) | {pair_rate:,.0f} | 1.00 |")
        for humans, robots in [(1, 1)] + [t for t in teams if t != (1, 1)]:
            config = ts.ConveyorConfig(n=n, humans=humans, robots=robots)
            p = config.params()
            start = _start_row(config)
            agents = humans + robots
            team_steps(start.copy(), p, n + 4, agents, 10, np.random.default_rng(0))
            rng = np.random.default_rng(1)
            done, tic = 0, time.perf_counter()
            while time.perf_counter() - tic < seconds:
                team_steps(start.copy(), p, n + 4, agents, 50_000, rng)
                done += 50_000
            rate = done / (time.perf_counter() - tic)
            print(f"| {n} | {humans} + {robots} | {rate:,.0f} | {rate / pair_rate:.2f} |")


def _start_row(config):
    """Everyone at home: the start under the default rules, for any team."""
    import numpy as np

    from taskstream.conveyor import kernel
    from taskstream.conveyor.layout import human_column, robot_column, state_size

    row = np.zeros(state_size(config.humans, config.robots), dtype=np.int64)
    for i in range(config.humans):
        row[human_column(config.humans, i)] = kernel.human_home(config.n, i)
    for j in range(config.robots):
        row[robot_column(config.humans, j)] = kernel.robot_home(config.n, config.humans, j)
    return row


def _run(tree: Path, sizes: list[int], seconds: float) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", "--seconds", str(seconds)]
    cmd += ["--n", *map(str, sizes)]
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True, cwd=tree)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", type=Path, help="another checkout to compare the pair with")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--n", type=int, nargs="+", default=[5, 13])
    parser.add_argument("--seconds", type=float, default=2.0, help="timed seconds a case")
    parser.add_argument("--teams", nargs="*", default=[], help="teams as KxM, e.g. 2x1 3x3")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        pair_worker(args.n, args.seconds)
        return
    if args.teams:
        teams = [tuple(int(x) for x in t.split("x")) for t in args.teams]
        team_rates(teams, args.n, args.seconds)
    if args.old is None:
        return
    ratios: dict[int, list[float]] = {n: [] for n in args.n}
    for r in range(args.rounds):
        order = [("new", HERE), ("old", args.old)]
        runs = dict(
            (name, _run(tree, args.n, args.seconds)) for name, tree in order[:: 1 - 2 * (r % 2)]
        )
        for n in args.n:
            new, old = runs["new"][str(n)], runs["old"][str(n)]
            if new["check"] != old["check"]:
                sys.exit(f"n = {n}: the two trees reach different states; no comparison")
            ratios[n].append(new["rate"] / old["rate"])
            print(
                f"round {r + 1}, n = {n}: new {new['rate']:,.0f}, old {old['rate']:,.0f} "
                f"steps/s, new/old {ratios[n][-1]:.3f}",
                flush=True,
            )
    for n in args.n:
        print(
            f"n = {n}: median new/old {statistics.median(ratios[n]):.3f} over {args.rounds} rounds"
        )


if __name__ == "__main__":
    main()
