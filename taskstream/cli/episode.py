"""`taskstream episode`: one trial, drawn step by step."""

from __future__ import annotations

import argparse

from ..conveyor import ConveyorModel
from ..episode import run_episode
from .common import (
    CliError,
    add_scenario_and_allocator,
    allocator_from_args,
    int_arg,
    scenario_from_args,
)


def add_parser(commands, argv: list[str]) -> None:
    parser = commands.add_parser(
        "episode",
        help="play one trial step by step, drawn in the terminal",
        description="Play one trial and draw every step: the belt, the agents, the joint "
        "action and its reward.",
    )
    parser.add_argument("--seed", type=int_arg, default=0, help="seed of the trial (default 0)")
    add_scenario_and_allocator(parser, argv, default="heuristic")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    model = ConveyorModel(scenario_from_args(args))
    allocator = allocator_from_args(args, model, args.seed)
    try:
        record = run_episode(model, allocator, args.arrivals, seed=args.seed, trace=True)
    except ValueError as err:
        raise CliError(str(err)) from None
    print(model.render(model.initial_state()))
    for k, step in enumerate(record.trace, start=1):
        events = [name for name, happened in vars(step.info).items() if happened]
        print()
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
