"""`taskstream serve`: the allocation service (docs/service.md) on uvicorn.

Each setting is a flag and an environment variable (`ServiceSettings`); FastAPI and
uvicorn come with the `service` extra and are imported only when serving.
"""

from __future__ import annotations

import argparse
import dataclasses
import os

from ..service.settings import ServiceSettings
from .common import CliError


def add_parser(commands, argv: list[str]) -> None:
    parser = commands.add_parser(
        "serve",
        help="serve decisions over HTTP within deadlines (a cell's controller calls it)",
        description="Run the allocation service: sessions (a scenario, a pair's or a "
        "team's, and an allocator, built once) answer decisions within the deadline each "
        "request names, with "
        "Algorithm 1 as the flagged fallback (docs/service.md). Needs "
        "pip install 'taskstream[service]'. Each flag's environment variable is given "
        "in its help; a flag overrides it.",
    )
    for f in dataclasses.fields(ServiceSettings):
        env = f.metadata["env"]
        kind = {int: int, float: float}.get(type(f.default), str)
        shown = "none" if f.default is None else f.default
        parser.add_argument(
            "--" + f.name.replace("_", "-"),
            dest=f.name,
            type=kind,
            default=None,
            metavar=f.name.upper(),
            help=f"{f.metadata['help']} (${env}; default {shown})",
        )
    parser.add_argument(
        "--log-level",
        default="warning",
        choices=("critical", "error", "warning", "info", "debug"),
        help="uvicorn's log level (default warning)",
    )
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    overrides = {f.name: getattr(args, f.name) for f in dataclasses.fields(ServiceSettings)}
    try:
        settings = ServiceSettings.from_env(**overrides)
    except ValueError as err:
        raise CliError(str(err)) from None
    try:
        import uvicorn

        import taskstream.service.app  # noqa: F401 (FastAPI is there)
    except ImportError as err:
        raise CliError(
            f"the service needs its extra ({err.name} is missing); allowed: "
            "pip install 'taskstream[service]'"
        ) from None
    os.environ.update(settings.to_env())  # the worker processes read them
    uvicorn.run(
        "taskstream.service.app:create_app_from_env",
        factory=True,
        host=settings.host,
        port=settings.port,
        workers=settings.workers,
        log_level=args.log_level,
        timeout_graceful_shutdown=5,
    )
    return 0
