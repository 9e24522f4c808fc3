"""`taskstream run`: many trials of one allocator in one scenario, and their table.

It is a one-cell experiment: the trials go through the experiments runner (process
pool or Ray, progress bar) into the results database as they finish, so running
the same command again resumes, and a longer --trials extends what is there.
"""

from __future__ import annotations

import argparse
import hashlib
import json
from pathlib import Path

from ..allocators import allocator_presets
from ..conveyor import ConveyorModel
from ..conveyor.team import counted
from ..experiments import ResultsMismatchError, ResultStore, StoreError, run_experiment
from ..experiments.report import cells_of
from ..experiments.runner import BACKENDS
from ..experiments.spec import AllocatorSpec, ExperimentSpec, ScenarioSpec
from ..experiments.stats import mean_interval
from .common import (
    CliError,
    add_scenario_and_allocator,
    allocator_from_args,
    int_arg,
    scenario_from_args,
)

#: (row key, column title) of the printed table, docs/scenario.md's metrics of a trial.
METRICS = (
    ("total_reward", "total reward"),
    ("packed", "packed"),
    ("missed", "missed"),
    ("human_rests", "human rests"),
    ("robot_rests", "robot rests"),
    ("rests", "rests (both)"),
    ("collisions", "collisions"),
    ("human_failures", "human failures"),
)


def add_parser(commands, argv: list[str]) -> None:
    parser = commands.add_parser(
        "run",
        help="run trials of one allocator and print mean ± 95%% intervals",
        description="Run --trials trials of one allocator in one scenario over a process "
        "pool and print each metric's mean with its 95% Student-t interval. Trials are "
        "stored as they finish (--results); the same command again resumes.",
    )
    parser.add_argument("--trials", type=int_arg, default=50, help="trials (default 50)")
    parser.add_argument(
        "--seed", type=int_arg, default=0, help="base seed of the trials (default 0)"
    )
    parser.add_argument(
        "--jobs", type=int_arg, default=None, help="trials at once (default: every core)"
    )
    parser.add_argument(
        "--backend", choices=BACKENDS, default="local", help="local pool or ray (default local)"
    )
    parser.add_argument(
        "--results",
        default="results/run.sqlite",
        metavar="PATH",
        help="SQLite database the trials go to (default results/run.sqlite)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    add_scenario_and_allocator(parser, argv, default="mcts")
    parser.set_defaults(handler=run)


def build_spec(args: argparse.Namespace) -> ExperimentSpec:
    """The one-cell experiment the flags describe; its name encodes every setting."""
    if args.trials < 1:
        raise CliError(f"--trials: got {args.trials}; allowed: an integer >= 1")
    config = scenario_from_args(args, teams=True)
    allocator = allocator_from_args(args, ConveyorModel(config), args.seed)  # checks options
    given = {
        key[len("option_") :]: value
        for key, value in vars(args).items()
        if key.startswith("option_") and value is not None
    }
    preset = allocator_presets(args.allocator).get(args.preset, {}) if args.preset else {}
    options = tuple(sorted({**preset, **given}.items()))
    settings = json.dumps(
        [args.allocator, options, config.to_dict(), args.arrivals, args.seed], sort_keys=True
    )
    digest = hashlib.sha256(settings.encode()).hexdigest()[:10]
    label = getattr(allocator, "name", args.allocator)
    return ExperimentSpec(
        name=f"run-{args.allocator.replace(':', '.')}-n{config.n}-{digest}",
        seed=args.seed,
        trials=args.trials,
        allocators=(AllocatorSpec(label=label, name=args.allocator, options=options),),
        scenarios=(
            ScenarioSpec(name="scenario", config=config, arrivals=args.arrivals,
                         allocators=(label,)),
        ),
        description=settings,
    )  # fmt: skip


def run(args: argparse.Namespace) -> int:
    spec = build_spec(args)
    try:
        summary = run_experiment(
            spec, args.results, jobs=args.jobs, backend=args.backend, progress=not args.quiet
        )
    except (ValueError, RuntimeError, ResultsMismatchError, StoreError) as err:
        raise CliError(str(err)) from None
    try:
        with ResultStore(args.results, readonly=True) as store:
            rows = [r for r in store.rows(spec.name) if r["trial"] < spec.trials]
    except StoreError as err:
        raise CliError(str(err)) from None
    (cell,) = cells_of(rows)
    options = ", ".join(f"{k}={v}" for k, v in spec.allocators[0].options) or "defaults"
    print(
        f"{spec.allocators[0].label} ({options}), n = {spec.scenarios[0].config.n}, "
        f"arrivals {args.arrivals}, {len(rows)} trials, seed {args.seed}"
    )
    width = max(len(title) for _, title in METRICS)
    for key, title in METRICS:
        print(f"  {title:<{width}}  {cell.interval(key).format(2)}")
    print(
        f"  {'s / decision':<{width}}  {cell.interval('decision_seconds').format(4)}"
        f"    (results: {Path(args.results)}, experiment {spec.name})"
    )
    config = spec.scenarios[0].config
    if not config.is_pair:
        _print_agents(rows, config)
    if summary.failed:
        raise CliError(f"{len(summary.failed)} trial(s) failed; run the command again to retry")
    return 0


def _print_agents(rows: list[dict], config) -> None:
    """Each agent's share of a team's trials: delivered, rests (a human's) and yields."""
    team = f"{counted(config.humans, 'human')}, {counted(config.robots, 'robot')}"
    print(f"  each agent ({team}), mean ± 95%:")
    trials = [json.loads(r["agents"]) for r in rows]
    names = [a["name"] for a in trials[0]]
    width = max(len(name) for name in names)
    for k, name in enumerate(names):
        figures = []
        for key in ("delivered", "rests", "yields"):
            if key == "rests" and not name.startswith("human"):
                continue
            values = [agents[k][key] for agents in trials]
            figures.append(f"{key} {mean_interval(values).format(2)}")
        print(f"    {name:<{width}}  " + ", ".join(figures))
