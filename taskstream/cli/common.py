"""What the commands share: scenario flags, allocator flags, and one-line errors.

Scenario flags (--n, --lr-bias, ...) are made from ConveyorConfig's fields, and an
allocator's flags from its keyword options, so a new field or option is on the
command line without touching the CLI.
"""

from __future__ import annotations

import argparse
import dataclasses

from ..allocators import (
    allocator_option_help,
    allocator_options,
    make_allocator,
    registered_names,
)
from ..conveyor import ConveyorConfig, ConveyorModel
from ..conveyor.config import PRESETS, RULES


class CliError(Exception):
    """A user's mistake, reported as one line."""


def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def add_scenario_flags(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("scenario (defaults: docs/scenario.md)")
    group.add_argument(
        "--preset",
        default=None,
        help="a named set of rules and allocator options: "
        + ", ".join(repr(k) for k in PRESETS)
        + " ('boxpusher': the paper's published code); the flags below override it",
    )
    for f in dataclasses.fields(ConveyorConfig):
        if f.name in RULES:
            kind, metavar = _choice_parser(f.name), "|".join(RULES[f.name])
        else:
            kind = _number_parser(int if f.type in ("int", int) else float)
            metavar = f.type.upper() if isinstance(f.type, str) else "X"
        group.add_argument(
            _flag(f.name),
            dest=f"scenario_{f.name}",
            type=kind,
            default=None,
            metavar=metavar,
            help=f"{f.metadata.get('help', '')} (default {f.default})",
        )
    group.add_argument(
        "--arrivals",
        default="paper",
        help="'paper' (the paper's text's fixed sequence), 'boxpusher' (the paper's code's), "
        "'bernoulli' (p-arrival each step), or a 0/1 string such as 1101... (default paper)",
    )


def scenario_from_args(args: argparse.Namespace) -> ConveyorConfig:
    values = {
        f.name: getattr(args, f"scenario_{f.name}")
        for f in dataclasses.fields(ConveyorConfig)
        if getattr(args, f"scenario_{f.name}") is not None
    }
    preset = getattr(args, "preset", None)
    try:
        if preset is not None:
            return ConveyorConfig.preset(preset, **values)
        return ConveyorConfig(**values)
    except ValueError as err:
        field_name, _, reason = str(err).partition(": ")
        if field_name in ConveyorConfig.field_names() or field_name == "preset":
            raise CliError(f"{_flag(field_name)}: {reason}") from None
        raise CliError(str(err)) from None


def _number_parser(kind: type):
    def parse(text: str):
        try:
            return kind(text)
        except ValueError:
            what = "an integer" if kind is int else "a number"
            raise argparse.ArgumentTypeError(f"got {text!r}; allowed: {what}") from None

    parse.__name__ = kind.__name__
    return parse


def _choice_parser(name: str):
    def parse(text: str):
        if text not in RULES[name]:
            allowed = ", ".join(RULES[name])
            raise argparse.ArgumentTypeError(f"got {text!r}; allowed: {allowed}")
        return text

    parse.__name__ = name
    return parse


def _option_parser(default):
    if isinstance(default, bool):

        def parse(text: str):
            if text.lower() in ("1", "true", "yes", "on"):
                return True
            if text.lower() in ("0", "false", "no", "off"):
                return False
            raise argparse.ArgumentTypeError(f"got {text!r}; allowed: true or false")

        return parse
    if isinstance(default, int):
        return _number_parser(int)
    if isinstance(default, float):
        return _number_parser(float)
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
    helps = allocator_option_help(allocator)
    flags = {}
    for name, default in options.items():
        flag = _flag(name)
        if flag in parser._option_string_actions:  # taken by the command (e.g. --arrivals)
            flag = _flag(f"allocator_{name}")
        flags[name] = flag
        group.add_argument(
            flag,
            dest=f"option_{name}",
            type=_option_parser(default),
            default=None,
            metavar="VALUE",
            help=f"{helps.get(name, '')} (default {default})".strip(),
        )
    parser.set_defaults(allocator_flags=flags)


def allocator_from_args(args: argparse.Namespace, model: ConveyorModel, seed: int | None):
    options = {
        key[len("option_") :]: value
        for key, value in vars(args).items()
        if key.startswith("option_") and value is not None
    }
    preset = getattr(args, "preset", None)
    try:
        return make_allocator(args.allocator, model, seed=seed, preset=preset, **options)
    except ValueError as err:
        name, _, reason = str(err).partition(": ")
        if name in options:
            flag = getattr(args, "allocator_flags", {}).get(name, _flag(name))
            raise CliError(f"{flag}: {reason}") from None
        if name in ConveyorConfig.field_names() or name == "preset":
            raise CliError(f"{_flag(name)}: {reason}") from None  # a limit on the scenario
        raise CliError(str(err)) from None


def add_scenario_and_allocator(parser: argparse.ArgumentParser, argv: list[str], default: str):
    """--allocator, the scenario's flags, and the chosen allocator's own flags."""
    parser.add_argument(
        "--allocator",
        default=default,
        help=f"one of {', '.join(registered_names())}, or 'package.module:Class' "
        f"(default {default}); with it given, --help lists its options",
    )
    add_scenario_flags(parser)
    add_allocator_flags(parser, pre_parse_allocator(argv) or default)


def pre_parse_allocator(argv: list[str]) -> str | None:
    """The --allocator given on the command line, if any, before the full parse."""
    probe = argparse.ArgumentParser(add_help=False)
    probe.add_argument("--allocator", default=None)
    known, _ = probe.parse_known_args(argv)
    return known.allocator


int_arg = _number_parser(int)
