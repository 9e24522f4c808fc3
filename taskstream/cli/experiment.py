"""`taskstream experiment run|report|export|recover`: run an experiment file, report,
export, recover a damaged results file."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..experiments import (
    ExperimentFileError,
    ResultsMismatchError,
    ResultStore,
    StoreError,
    export_csv,
    export_parquet,
    load,
    run_experiment,
)
from ..experiments.runner import BACKENDS, describe_keys, describe_run
from .common import CliError, file_error, int_arg


def add_parser(commands, argv: list[str]) -> None:
    parser = commands.add_parser(
        "experiment",
        help="run an experiment file, report on its results, export them",
        description="Experiments: scenarios x allocators x trials from a TOML file, run in "
        "parallel and resumable, reported beside the paper's tables (docs/experiments.md).",
    )
    sub = parser.add_subparsers(dest="action", metavar="ACTION", required=True)

    run = sub.add_parser(
        "run",
        help="run (or resume) an experiment file",
        description="Run every trial of FILE not yet in the results database; each finished "
        "trial is stored at once, so running the same command again resumes.",
    )
    run.add_argument("file", metavar="FILE", help="the experiment file (TOML)")
    run.add_argument(
        "--jobs",
        type=int_arg,
        default=None,
        help="trials run at once (default: every core; on Ray, every CPU of the cluster)",
    )
    run.add_argument(
        "--backend",
        choices=BACKENDS,
        default="local",
        help="local: a process pool on this machine; ray: a Ray cluster "
        "(pip install 'taskstream[ray]') (default local)",
    )
    run.add_argument(
        "--address", default=None, help="the Ray cluster's address (default: start a local Ray)"
    )
    run.add_argument(
        "--results",
        default=None,
        metavar="PATH",
        help="the SQLite database (default results/NAME.sqlite, NAME the experiment's name)",
    )
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(handler=run_command)

    report = sub.add_parser(
        "report",
        help="write the report (Markdown, HTML, PNG figures) of a results database",
        description="Write report.md, report.html and the figures: the paper's tables with "
        "ours beside them, paired differences, how the ranking of allocators changes across "
        "scenarios, Fig. 3 and Fig. 4, and a viewer of each cell's best, median and worst trial.",
    )
    report.add_argument("results", metavar="RESULTS", help="the SQLite results database")
    report.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help="output folder (default: RESULTS without .sqlite, plus '-report')",
    )
    report.add_argument(
        "--experiment", default=None, help="which experiment, if the database holds several"
    )
    report.add_argument(
        "--no-viewers",
        action="store_true",
        help="skip the episode viewers of each cell's best, median and worst trial (their "
        "replays run the allocator again: MCTS takes a while)",
    )
    report.add_argument(
        "--baseline",
        default=None,
        metavar="SCENARIO",
        help="the scenario the ranking across scenarios compares with (default: the one "
        "named 'baseline', else the first)",
    )
    report.set_defaults(handler=report_command)

    export = sub.add_parser("export", help="export a results database to CSV or Parquet")
    export.add_argument("results", metavar="RESULTS", help="the SQLite results database")
    export.add_argument(
        "--format",
        choices=("csv", "parquet"),
        default="csv",
        help="csv, or parquet (pip install 'taskstream[parquet]') (default csv)",
    )
    export.add_argument(
        "--out",
        default=None,
        metavar="PATH",
        help="output file (default: RESULTS with the format's suffix)",
    )
    export.add_argument("--experiment", default=None, help="only this experiment's trials")
    export.set_defaults(handler=export_command)

    recover = sub.add_parser(
        "recover",
        help="copy what a damaged results database still holds into a new one",
        description="Read every trial a damaged results database still holds, row by row, "
        "and store them in a new database (the damaged one is only read); running the "
        "experiment with --results NEW then runs the lost trials again.",
    )
    recover.add_argument("results", metavar="RESULTS", help="the damaged SQLite database")
    recover.add_argument(
        "--out",
        default=None,
        metavar="PATH",
        help="the new database (default: RESULTS without .sqlite, plus '-recovered.sqlite')",
    )
    recover.set_defaults(handler=recover_command)


def run_command(args: argparse.Namespace) -> int:
    try:
        spec = load(args.file)
    except ExperimentFileError as err:
        raise CliError(str(err)) from None
    results = Path(args.results or Path("results") / f"{spec.name}.sqlite")
    try:
        summary = run_experiment(
            spec,
            results,
            jobs=args.jobs,
            backend=args.backend,
            address=args.address,
            progress=not args.quiet,
        )
    except (ResultsMismatchError, StoreError, RuntimeError, ValueError) as err:
        raise CliError(str(err)) from None
    print(
        f"{spec.name}: {summary.finished} trials run, {summary.skipped} already stored, "
        f"{len(summary.failed)} failed, of {summary.planned}, in {summary.seconds:.0f} s; "
        f"results in {results}"
    )
    for line in sharing_lines(summary):
        print(line)
    if summary.failed:
        print("failed trials are retried by running the same command again")
        return 1
    return 0


def sharing_lines(summary) -> list[str]:
    """What a run did beside the other runs it met on its file (none: no lines)."""
    if not (summary.others or summary.found or summary.left):
        return []
    lines = [f"{describe_run(r)} was writing the same file" for r in summary.others]
    if summary.stored:
        lines.append(f"  this run ran and stored {describe_keys(summary.stored)}")
    if summary.found:
        lines.append(
            f"  {len(summary.found)} stored by the other run meanwhile (not run here): "
            f"{describe_keys(summary.found)}"
        )
    if summary.left:
        lines.append(
            f"  {len(summary.left)} left to the other run, still going (run this command "
            f"again once it ends, to run any it did not store): {describe_keys(summary.left)}"
        )
    return lines


def _open(path: str) -> ResultStore:
    if not Path(path).is_file():
        raise CliError(f"RESULTS: no file {path!r}; allowed: a database made by 'experiment run'")
    try:
        return ResultStore(path, readonly=True)
    except StoreError as err:
        raise CliError(str(err)) from None


def _read(store: ResultStore, read):
    """`read(store)`, a fault of the file as one line."""
    try:
        return read(store)
    except StoreError as err:
        raise CliError(str(err)) from None


def _rows(store: ResultStore, experiment: str | None, *, one: bool) -> list[dict]:
    names = store.experiments()
    if experiment is not None and experiment not in names:
        raise CliError(
            f"--experiment: got {experiment!r}; allowed: {', '.join(names) or 'none stored'}"
        )
    if experiment is None and one and len(names) > 1:
        raise CliError(f"--experiment: the database holds {', '.join(names)}; choose one")
    return store.rows(experiment)


def report_command(args: argparse.Namespace) -> int:
    from ..experiments.report import write_report

    with _open(args.results) as store:
        rows = _read(store, lambda s: _rows(s, args.experiment, one=True))
        exact = {
            scenario: entry["exact_values"]
            for scenario, entry in _read(store, lambda s: s.exact(rows[0]["experiment"])).items()
        } if rows else {}  # fmt: skip
    if not rows:
        raise CliError(f"RESULTS: {args.results} holds no trials")
    out = Path(args.out) if args.out else _beside(args.results, "-report")
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    if args.baseline is not None and args.baseline not in scenarios:
        raise CliError(
            f"--baseline: got {args.baseline!r}; allowed: a scenario of the results "
            f"({', '.join(scenarios)})"
        )
    try:
        files = write_report(
            rows, out, exact=exact, viewers=not args.no_viewers, baseline=args.baseline
        )
    except OSError as err:
        raise file_error(err, "the report", "--out") from None
    print(f"report: {files.html} (and {files.markdown.name}, {len(files.figures)} figures)")
    return 0


def export_command(args: argparse.Namespace) -> int:
    with _open(args.results) as store:
        rows = _read(store, lambda s: _rows(s, args.experiment, one=False))
    out = Path(args.out) if args.out else _beside(args.results, f".{args.format}")
    try:
        (export_csv if args.format == "csv" else export_parquet)(rows, out)
    except RuntimeError as err:
        raise CliError(str(err)) from None
    except OSError as err:
        raise file_error(err, "the export", "--out") from None
    print(f"exported {len(rows)} trials to {out}")
    return 0


def recover_command(args: argparse.Namespace) -> int:
    from ..experiments.salvage import salvage

    out = Path(args.out) if args.out else _beside(args.results, "-recovered.sqlite")
    try:
        copied = salvage(args.results, out)
    except StoreError as err:
        raise CliError(str(err)) from None
    lost = "some" if copied.unreadable is None else copied.unreadable
    print(
        f"recovered {copied.trials} trials and {copied.exact} exact solutions of "
        f"{args.results} into {out} ({lost} trials could not be read); run the lost ones "
        f"again with 'taskstream experiment run FILE --results {out}'"
    )
    return 0


def _beside(path: str, suffix: str) -> Path:
    p = Path(path)
    return p.with_name(p.stem + suffix) if suffix.startswith("-") else p.with_suffix(suffix)
