"""`taskstream fidelity`: the paper's text against its code, one difference at a time."""

from __future__ import annotations

import argparse
import os
import platform
from pathlib import Path

from ..experiments import fidelity
from ..experiments.fidelity_report import markdown
from .common import CliError, int_arg


def add_parser(commands, argv: list[str]) -> None:
    parser = commands.add_parser(
        "fidelity",
        help="measure every difference between the paper's text and its code, one at a time, "
        "and write docs/fidelity.md",
        description="Start from docs/scenario.md's rules and allocators, and from the paper's "
        "published code (the 'boxpusher' presets); switch one difference at a time (a rule "
        "field, the trial's arrivals, an allocator quirk) and measure every allocator's "
        "expected total reward: exact by dynamic programming for random, greedy, heuristic "
        "and the optimum, paired trials for MCTS. Results are cached as they come; the same "
        "command resumes an interrupted run. About an hour on 2 cores at n = 5.",
    )
    parser.add_argument("--n", type=int_arg, default=5, metavar="INT", help="belt length (5)")
    parser.add_argument(
        "--trials", type=int_arg, default=50, metavar="INT", help="MCTS trials a row (50)"
    )
    parser.add_argument("--jobs", type=int_arg, default=2, metavar="INT", help="processes (2)")
    parser.add_argument(
        "--iterations",
        type=int_arg,
        default=fidelity.ITERATIONS,
        metavar="INT",
        help=f"MCTS iterations a decision ({fidelity.ITERATIONS}: the authors' pulls)",
    )
    parser.add_argument(
        "--cache",
        default="results/fidelity.jsonl",
        metavar="PATH",
        help="where finished measurements are kept (default results/fidelity.jsonl)",
    )
    parser.add_argument(
        "--output",
        default="docs/fidelity.md",
        metavar="PATH",
        help="the page written (default docs/fidelity.md)",
    )
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    for flag, value, low in (
        ("--n", args.n, 1),
        ("--trials", args.trials, 2),
        ("--jobs", args.jobs, 1),
    ):
        if value < low:
            raise CliError(f"{flag}: got {value}; allowed: an integer >= {low}")
    if args.n > 6:
        raise CliError(f"--n: got {args.n}; allowed: 1 .. 6 (the exact solver's limit)")
    from tqdm import tqdm

    bar = tqdm(desc="fidelity", unit="job", disable=None)

    def progress(done: int, total: int) -> None:
        bar.total = total
        bar.update(done - bar.n)

    try:
        results = fidelity.run(
            args.n, args.trials, args.cache, args.jobs, progress, iterations=args.iterations
        )
    finally:
        bar.close()
    machine = f"{_cpu_name()}, {os.cpu_count()} cores, Python {platform.python_version()}"
    text = markdown(args.n, args.trials, results, machine=machine, iterations=args.iterations)
    Path(args.output).parent.mkdir(parents=True, exist_ok=True)
    Path(args.output).write_text(text, encoding="utf-8")
    print(f"wrote {args.output}")
    return 0


def _cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.partition(":")[2].strip()
    except OSError:
        pass
    return platform.machine()
