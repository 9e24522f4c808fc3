"""`taskstream optimal`: the optimum, the clairvoyant bound and the allocators' exact values."""

from __future__ import annotations

import argparse
import json

from ..conveyor import ConveyorModel
from ..exact import MAX_SOLVE_BYTES, estimated_bytes, exact_values
from ..exact.clairvoyant import MAX_BOUND_BYTES, RELAXATIONS, bound_values
from ..exact.team import MAX_TEAM_BYTES, needs_team_solver
from .common import CliError, add_scenario_flags, int_arg, scenario_from_args


def add_parser(commands, argv: list[str]) -> None:
    parser = commands.add_parser(
        "optimal",
        help="exact dynamic programming: the optimum, the clairvoyant bound, and the exact "
        "expected reward of random, greedy and heuristic",
        description="Solve the scenario exactly by dynamic programming over its reachable "
        "states: V* (the best policy when arrivals are Bernoulli(p) or a schedule, what a "
        "planner can know), the clairvoyant bound for the fixed sequence (the best "
        "possible knowing every arrival in advance), and the exact expected total reward "
        "and packed of the optimal policy, random, greedy and heuristic under --arrivals. "
        "No sampling: the figures are exact. n = 5 at horizon 30 takes seconds, n = 7 "
        "minutes (docs/optimal.md).",
    )
    parser.add_argument(
        "--json", action="store_true", help="print one JSON object instead of a table"
    )
    parser.add_argument(
        "--max-memory-mb",
        type=int_arg,
        default=None,
        metavar="MB",
        help="refuse configurations whose solve would allocate more than this many MiB "
        f"(default {MAX_SOLVE_BYTES // 2**20}: n <= 7 at horizon 30; for the bound alone "
        f"{MAX_BOUND_BYTES // 2**20}; a team's {MAX_TEAM_BYTES // 2**20})",
    )
    parser.add_argument(
        "--bound-only",
        action="store_true",
        help="compute the clairvoyant bound alone, over the fixed sequence's reachable "
        "states (any n; automatic when the exact solve is over --max-memory-mb)",
    )
    parser.add_argument(
        "--relax",
        choices=sorted(RELAXATIONS),
        default=None,
        help="with the bound: a looser upper bound over fewer states (docs/optimal.md)",
    )
    parser.add_argument(
        "--checkpoint",
        default=None,
        metavar="DIR",
        help="with the bound: write each finished stage to DIR and resume from what DIR "
        "holds, so that a long solve stopped anywhere goes on where it stopped",
    )
    add_scenario_flags(parser)
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    config = scenario_from_args(args, teams=True)
    ConveyorModel(config)  # the same validation as every command
    team = needs_team_solver(config)
    bar = None if args.json else _ProgressBar()
    mb = args.max_memory_mb
    limit = None if mb is None else mb * 2**20  # None: each solver's own default
    bound_only = args.bound_only or args.relax is not None or args.checkpoint is not None
    try:
        if not bound_only and args.arrivals != "bernoulli" and not team:
            bound_only = estimated_bytes(config) > (limit or MAX_SOLVE_BYTES)
        if bound_only:
            values = bound_values(
                config,
                args.arrivals,
                relax=args.relax,
                max_bytes=limit,
                parallel=True,
                progress=bar,
                checkpoint=args.checkpoint,
            )
        else:
            values = exact_values(
                config,
                args.arrivals,
                rules="boxpusher" if args.preset == "boxpusher" else "spec",
                progress=bar,
                max_bytes=limit,
            )
    except ValueError as err:
        raise CliError(str(err)) from None
    finally:
        if bar is not None:
            bar.close()
    if args.json:
        print(json.dumps(values, indent=2))
    else:
        print(format_table(values))
    return 0


class _ProgressBar:
    """tqdm bars for the forward and backward passes, on stderr (silent when not a TTY)."""

    def __init__(self) -> None:
        self.bars = {}

    def __call__(self, phase: str, done: int, total: int) -> None:
        from tqdm import tqdm

        if phase not in self.bars:
            self.bars[phase] = tqdm(
                total=total, desc=f"{phase} pass", unit="stage", leave=False, disable=None
            )
        self.bars[phase].update(done - self.bars[phase].n)

    def close(self) -> None:
        for bar in self.bars.values():
            bar.close()


def format_bound(values: dict) -> str:
    c = values["config"]
    b = values["bound"]
    return "\n".join(
        [
            f"clairvoyant bound: n={c['n']}, horizon {c['horizon']}, lr_bias {c['lr_bias']}"
            f"{_team_words(c)}; fixed sequence {values['sequence']}",
            f"{values['reachable_states']:,} reachable (state, stage) pairs (largest stage "
            f"{b['largest_stage']:,}), {b['cpu_seconds']:.1f} CPU s, peak "
            f"{b['peak_bytes'] / 2**20:.0f} MiB",
            "",
            f"{'relaxed bound' if b['relax'] else 'clairvoyant bound'}: total reward "
            f"{b['total_reward']:.6f}, packed {b['packed']:.6f}",
            f"({b['what']}; no online allocator beats it on this sequence. V* and the "
            "allocators' exact values were not computed.)",
        ]
    )


def format_table(values: dict) -> str:
    if values.get("bound") is not None:
        return format_bound(values)
    c = values["config"]
    seq = values["sequence"]
    lines = [
        f"exact values: n={c['n']}, horizon {c['horizon']}, p_arrival {c['p_arrival']}, "
        f"lr_bias {c['lr_bias']}{_team_words(c)}; arrivals {values['arrivals']}"
        + (f"; fixed sequence {seq}" if seq is not None else ""),
        f"{values['reachable_states']:,} reachable (state, stage) pairs, solved in "
        f"{values['seconds']:.1f} s",
        "",
        f"{'':44s}{'total reward':>14s}{'packed':>12s}{'gap':>12s}",
    ]

    def line(label, pair, gap=""):
        return f"{label:44s}{pair['total_reward']:14.6f}{pair['packed']:12.6f}{gap:>12s}"

    modelled = "schedule" if "planner_arrivals" in c else "Bernoulli"
    lines.append(line(f"V* (optimal policy, {modelled} arrivals)", values["v_star"]))
    if values["clairvoyant"] is not None:
        lines.append(line("clairvoyant bound (the fixed sequence)", values["clairvoyant"]))
    lines.append("")
    lines.append(
        f"allocators under arrivals {values['arrivals']} (gap: below the "
        f"{'clairvoyant bound' if values['optimum_kind'] == 'clairvoyant' else 'V*'})"
    )
    best = values["optimum"]["total_reward"]
    for name, pair in values["allocators"].items():
        label = "optimal (the V* policy)" if name == "optimal" else name
        lines.append(line(f"  {label}", pair, f"{best - pair['total_reward']:.6f}"))
    return "\n".join(lines)


def _team_words(c: dict) -> str:
    humans, robots = c.get("humans", 1), c.get("robots", 1)
    if humans == 1 and robots == 1:
        return ""
    return f", {humans} human{'s' * (humans > 1)} and {robots} robot{'s' * (robots > 1)}"
