"""How long an experiment file will take: a few trials of each cell, timed, projected.

    python benchmarks/experiment_budget.py experiments/paper.toml --sample 2 --jobs 2
    python benchmarks/experiment_budget.py experiments/paper.toml --iterations 30000

Runs `--sample` trials of every (scenario, allocator) cell in this process (CPU
time, so other load on the machine matters less), then prints each cell's seconds
a trial and the whole file's projected wall time on `--jobs` cores. `--iterations`
overrides every allocator's `iterations` option, to choose a budget.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

from taskstream.experiments import load, plan, run_trial


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("file")
    parser.add_argument("--sample", type=int, default=2, help="trials timed per cell")
    parser.add_argument("--jobs", type=int, default=2, help="cores of the projection")
    parser.add_argument("--iterations", type=int, default=None)
    args = parser.parse_args()

    spec = load(args.file)
    tasks = plan(spec)
    if args.iterations is not None:
        tasks = [
            dataclasses.replace(
                t,
                options=tuple(
                    (k, args.iterations if k == "iterations" else v) for k, v in t.options
                ),
            )
            for t in tasks
        ]
    total = 0.0
    print(f"{'scenario':<10} {'allocator':<28} {'s/trial':>9} {'s/decision':>11} {'cell s':>9}")
    for scenario, allocator in spec.cells():
        cell = [t for t in tasks if (t.scenario, t.allocator) == (scenario.name, allocator.label)]
        run_trial(cell[0])  # compile and warm up
        tic = time.process_time()
        rows = [run_trial(t) for t in cell[: args.sample]]
        per_trial = (time.process_time() - tic) / len(rows)
        decision = sum(r["decision_seconds"] for r in rows) / len(rows)
        trials = spec.trials_of(allocator)
        total += per_trial * trials
        print(
            f"{scenario.name:<10} {allocator.label:<28} {per_trial:9.3f} {decision:11.4f} "
            f"{per_trial * trials:9.1f}"
        )
    print(
        f"{spec.n_trials} trials: {total:.0f} CPU s in all, about {total / args.jobs / 60:.1f} "
        f"min on {args.jobs} cores (plus start-up and compilation)"
    )


if __name__ == "__main__":
    main()
