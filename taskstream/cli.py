"""The `taskstream` command line.

Scenario flags (--n, --lr-bias, ...) are made from ConveyorConfig's fields, and an
allocator's flags from its keyword options, so a new field or option is on the
command line without touching this file. Bad input ends in one line naming the
flag and what is allowed, never a traceback.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

from .allocators import allocator_options, make_allocator, registered_names
from .conveyor import ConveyorConfig, ConveyorModel
from .episode import run_episode


class CliError(Exception):
    """A user's mistake, reported as one line."""


def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def add_scenario_flags(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("scenario (SPEC.md's defaults)")
    for f in dataclasses.fields(ConveyorConfig):
        group.add_argument(
            _flag(f.name),
            dest=f"scenario_{f.name}",
            type=_number_parser(f.name, int if f.type in ("int", int) else float),
            default=None,
            metavar=f.type.upper() if isinstance(f.type, str) else "X",
            help=f"{f.metadata.get('help', '')} (default {f.default})",
        )
    group.add_argument(
        "--arrivals",
        default="paper",
        help="'paper' (SPEC.md's fixed sequence), 'bernoulli' (p-arrival each step), "
        "or a 0/1 string such as 1101... (default paper)",
    )


def scenario_from_args(args: argparse.Namespace) -> ConveyorConfig:
    values = {
        f.name: getattr(args, f"scenario_{f.name}")
        for f in dataclasses.fields(ConveyorConfig)
        if getattr(args, f"scenario_{f.name}") is not None
    }
    try:
        return ConveyorConfig(**values)
    except ValueError as err:
        field_name, _, reason = str(err).partition(": ")
        if field_name in ConveyorConfig.field_names():
            raise CliError(f"{_flag(field_name)}: {reason}") from None
        raise CliError(str(err)) from None


def _number_parser(name: str, kind: type):
    def parse(text: str):
        try:
            return kind(text)
        except ValueError:
            what = "an integer" if kind is int else "a number"
            raise argparse.ArgumentTypeError(f"got {text!r}; allowed: {what}") from None

    parse.__name__ = kind.__name__
    return parse


def _option_parser(name: str, default):
    if isinstance(default, bool):
        def parse(text: str):
            if text.lower() in ("1", "true", "yes", "on"):
                return True
            if text.lower() in ("0", "false", "no", "off"):
                return False
            raise argparse.ArgumentTypeError(f"got {text!r}; allowed: true or false")

        return parse
    if isinstance(default, int):
        return _number_parser(name, int)
    if isinstance(default, float):
        return _number_parser(name, float)
    if default is None:
        def parse(text: str):
            for kind in (int, float):
                try:
                    return kind(text)
                except ValueError:
                    pass
            return text

        return parse
    return str


def add_allocator_flags(parser: argparse.ArgumentParser, allocator: str | None) -> None:
    """Flags for the chosen allocator's keyword options (shown by --help once it is chosen)."""
    if allocator is None:
        return
    try:
        options = allocator_options(allocator)
    except ValueError:
        return  # reported when the allocator is built
    group = parser.add_argument_group(f"options of allocator {allocator!r}")
    for name, default in options.items():
        group.add_argument(
            _flag(name),
            dest=f"option_{name}",
            type=_option_parser(name, default),
            default=None,
            metavar="VALUE",
            help=f"(default {default})",
        )


def allocator_from_args(args: argparse.Namespace, model: ConveyorModel, seed: int | None):
    options = {
        key[len("option_"):]: value
        for key, value in vars(args).items()
        if key.startswith("option_") and value is not None
    }
    try:
        return make_allocator(args.allocator, model, seed=seed, **options)
    except ValueError as err:
        raise CliError(str(err)) from None


def _pre_parse_allocator(argv: list[str]) -> str | None:
    probe = argparse.ArgumentParser(add_help=False)
    probe.add_argument("--allocator", default=None)
    known, _ = probe.parse_known_args(argv)
    return known.allocator


def build_parser(argv: list[str]) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="taskstream",
        description="Task allocation for human-robot collaboration on a conveyor belt whose "
        "boxes appear and fall off while the team works (SPEC.md's scenario).",
        epilog="Run 'taskstream COMMAND --help' for a command's flags; with --allocator NAME "
        "given, --help also lists that allocator's options.",
    )
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    allocator = _pre_parse_allocator(argv)
    names = ", ".join(registered_names())

    episode = commands.add_parser(
        "episode",
        help="play one trial step by step, drawn in the terminal",
        description="Play one trial and draw every step: the belt, the agents, the joint "
        "action and its reward.",
    )
    episode.add_argument(
        "--allocator",
        default="heuristic",
        help=f"one of {names}, or 'package.module:Class' (default heuristic)",
    )
    episode.add_argument("--seed", type=_number_parser("seed", int), default=0,
                         help="seed of the trial (default 0)")
    add_scenario_flags(episode)
    add_allocator_flags(episode, allocator or "heuristic")
    episode.set_defaults(handler=cmd_episode)
    return parser


def cmd_episode(args: argparse.Namespace) -> int:
    config = scenario_from_args(args)
    model = ConveyorModel(config)
    allocator = allocator_from_args(args, model, args.seed)
    try:
        record = run_episode(model, allocator, args.arrivals, seed=args.seed, trace=True)
    except ValueError as err:
        raise CliError(str(err)) from None
    print(model.render(model.initial_state()))
    for k, step in enumerate(record.trace, start=1):
        print()
        events = [name for name, happened in vars(step.info).items() if happened]
        print(
            f"step {k}: robot {step.robot_action}, human {step.human_action}  ->  "
            f"reward {step.reward:+.2f}" + (f"  ({', '.join(events)})" if events else "")
        )
        print(model.render(step.next_state))
    print()
    print(
        f"total reward {record.total_reward:.2f}, packed {record.packed}, missed {record.missed}, "
        f"arrived {record.arrived}, collisions {record.collisions}, "
        f"human failures {record.human_failures}, rests {record.human_rests} human + "
        f"{record.robot_rests} robot"
    )
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    try:
        return args.handler(args)
    except CliError as err:
        print(f"taskstream {args.command}: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
