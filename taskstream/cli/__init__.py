"""The `taskstream` command line: one module a command, each adding its subparser.

Bad input ends in one line naming the flag and what is allowed, never a traceback.
"""

from __future__ import annotations

import argparse
import sys
import warnings

from . import decide, episode, experiment, fidelity, optimal, run, serve
from .common import CliError, file_error

COMMANDS = (run, episode, decide, experiment, optimal, fidelity, serve)


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a mistake is one line (what is wrong, and where help is), exit 2."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def build_parser(argv: list[str]) -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="taskstream",
        description="Task allocation for human-robot collaboration on a conveyor belt whose "
        "boxes appear and fall off while the team works (the scenario: docs/scenario.md).",
        epilog="Run 'taskstream COMMAND --help' for a command's flags; with --allocator NAME "
        "given, --help also lists that allocator's options.",
    )
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for command in COMMANDS:
        command.add_parser(commands, argv)
    return parser


def _one_line_warning(message, category, *_, **__) -> str:
    return f"taskstream: warning: {message}\n"


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    args = build_parser(argv).parse_args(argv)
    warnings.formatwarning = _one_line_warning
    try:
        try:
            return args.handler(args)
        except OSError as err:  # a file no command expected to fail on (a trace, a page)
            raise file_error(err) from None
    except CliError as err:
        print(f"taskstream {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"taskstream {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
