"""What the commands share: scenario flags, allocator flags, and one-line errors.

Scenario flags (--n, --lr-bias, ...) are made from ConveyorConfig's fields, and an
allocator's flags from its keyword options, so a new field or option is on the
command line without touching the CLI.
"""

from __future__ import annotations

import argparse
import dataclasses
import errno
import json

from ..allocators import (
    allocator_option_help,
    allocator_options,
    make_allocator,
    registered_names,
)
from ..conveyor import ConveyorConfig, ConveyorModel
from ..conveyor.config import PRESETS, RULES
from ..conveyor.team import require_pair


class CliError(Exception):
    """A user's mistake, or a fault of a file, reported as one line."""


#: What to do about an OS error, by errno (the rest: check the path, then run again).
_REMEDIES = {
    errno.ENOSPC: "free space, then run the same command again",
    errno.EDQUOT: "free space (a disk quota), then run the same command again",
    errno.EACCES: "make it writable, or write elsewhere{flag}",
    errno.EPERM: "make it writable, or write elsewhere{flag}",
    errno.EROFS: "the place is read-only: write elsewhere{flag}",
    errno.ENOENT: "make the folder first, or write elsewhere{flag}",
    errno.ENOTDIR: "a file stands where a folder is expected: write elsewhere{flag}",
    errno.EISDIR: "a folder stands where a file is expected: write elsewhere{flag}",
    errno.EFBIG: "the file grew past a size limit: free space or raise the limit, then "
    "run the same command again",
}


def file_error(err: OSError, what: str = "a file", flag: str = "") -> CliError:
    """The one line of an OSError met writing or reading `what`: the file, the error and
    what to do (`flag`: the option that names another place)."""
    where = err.filename or what
    remedy = _REMEDIES.get(
        err.errno, "check the path and the disk, then run the same command again{flag}"
    ).format(flag=f" (with {flag})" if flag else "")
    return CliError(f"{what}: {where}: {err.strerror or err}; {remedy}")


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
        elif f.name == "planner_arrivals":
            kind, metavar = _option_parser(None), "P|JSON"
        elif f.name == "human":
            kind, metavar = str, "MODEL|JSON"
        elif f.name in ("human_traits", "robot_traits"):
            kind, metavar = _json_list, "JSON"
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
        "'bernoulli' (p-arrival each step), a 0/1 string such as 1101..., or a process as JSON "
        'such as \'{"process": "bursty", ...}\' (docs/scenarios.md; default paper)',
    )


def scenario_from_args(args: argparse.Namespace, *, teams: bool = False) -> ConveyorConfig:
    """The scenario of the flags; a team (`--humans`, `--robots`, per-agent traits) only
    for a command that runs one (`teams`)."""
    values = {
        f.name: getattr(args, f"scenario_{f.name}")
        for f in dataclasses.fields(ConveyorConfig)
        if getattr(args, f"scenario_{f.name}") is not None
    }
    preset = getattr(args, "preset", None)
    try:
        if preset is not None:
            config = ConveyorConfig.preset(preset, **values)
        else:
            config = ConveyorConfig(**values)
        if not teams:
            require_pair(config, "--humans")  # this command runs a pair yet
        return config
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


def _json_list(text: str):
    """A list of tables given as JSON, such as '[{"lr_bias": 4}, {}]'."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError as err:
        raise argparse.ArgumentTypeError(
            f"got {text!r}: not JSON ({err.msg}); allowed: a list of tables such as "
            "'[{\"lr_bias\": 4}, {}]'"
        ) from None
    return value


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


def add_allocator_flags(parser: argparse.ArgumentParser, allocator: str | list[str] | None) -> None:
    """Flags for the chosen allocators' keyword options (shown by --help once chosen); an
    option several allocators share is one flag."""
    names = [allocator] if isinstance(allocator, str) else list(allocator or [])
    flags = {}
    for name in names:
        try:
            options = allocator_options(name)
        except ValueError:
            continue  # reported when the allocator is built
        fresh = {k: v for k, v in options.items() if k not in flags}
        if not fresh:
            continue
        group = parser.add_argument_group(f"options of allocator {name!r}")
        helps = allocator_option_help(name)
        for option, default in fresh.items():
            flag = _flag(option)
            if flag in parser._option_string_actions:  # taken by the command (--arrivals)
                flag = _flag(f"allocator_{option}")
            flags[option] = flag
            group.add_argument(
                flag,
                dest=f"option_{option}",
                type=_option_parser(default),
                default=None,
                metavar="VALUE",
                help=f"{helps.get(option, '')} (default {default})".strip(),
            )
    if flags:
        parser.set_defaults(allocator_flags=flags)


def flag_options(args: argparse.Namespace) -> dict:
    """The allocator options given as flags."""
    return {
        key[len("option_") :]: value
        for key, value in vars(args).items()
        if key.startswith("option_") and value is not None
    }


def allocator_from_args(
    args: argparse.Namespace,
    model: ConveyorModel,
    seed: int | None,
    name: str | None = None,
    options: dict | None = None,
    given: dict[str, str] | None = None,
):
    """Build `name` (default --allocator) with `options` (default: the option flags);
    `given`: how an option was written, where not as its flag (for the error line)."""
    name = args.allocator if name is None else name
    options = flag_options(args) if options is None else options
    preset = getattr(args, "preset", None)
    try:
        return make_allocator(name, model, seed=seed, preset=preset, **options)
    except ValueError as err:
        option, _, reason = str(err).partition(": ")
        if option in options:
            flag = (given or {}).get(option) or getattr(args, "allocator_flags", {}).get(
                option, _flag(option)
            )
            raise CliError(f"{flag}: {reason}") from None
        if option in ConveyorConfig.field_names() or option == "preset":
            raise CliError(f"{_flag(option)}: {reason}") from None  # a limit on the scenario
        raise CliError(str(err)) from None


def parse_option_value(name: str, option: str, text: str):
    """An option written as text (`NAME,key=value`), typed by the option's default."""
    try:
        default = allocator_options(name)[option]
    except (ValueError, KeyError):
        return _option_parser(None)(text)  # unknown: reported when the allocator is built
    try:
        return _option_parser(default)(text)
    except argparse.ArgumentTypeError as err:
        raise CliError(f"--compare {name},{option}={text}: {err}") from None


def add_scenario_and_allocator(
    parser: argparse.ArgumentParser, argv: list[str], default: str, names: list[str] | None = None
):
    """--allocator, the scenario's flags, and the chosen allocator's own flags (or those of
    `names`, the allocators a command runs instead)."""
    parser.add_argument(
        "--allocator",
        default=default,
        help=f"one of {', '.join(registered_names())}, or 'package.module:Class' "
        f"(default {default}); with it given, --help lists its options",
    )
    add_scenario_flags(parser)
    add_allocator_flags(parser, names or pre_parse_allocator(argv) or default)


def pre_parse_allocator(argv: list[str]) -> str | None:
    """The --allocator given on the command line, if any, before the full parse."""
    probe = argparse.ArgumentParser(add_help=False)
    probe.add_argument("--allocator", default=None)
    known, _ = probe.parse_known_args(argv)
    return known.allocator


int_arg = _number_parser(int)
