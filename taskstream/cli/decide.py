"""`taskstream decide`: one allocation for a state given as JSON, within a deadline.

For a cell's controller: the state comes in the JSON shape of `ConveyorState.to_dict`
(a file, or - for standard input), the joint action goes out as one JSON object. For a
team (`--humans`, `--robots`) the state is a `TeamState`'s JSON and the answer maps
each agent's name to its action.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from ..allocators.lookahead import LookaheadStats
from ..conveyor import ConveyorModel
from .common import (
    CliError,
    add_scenario_and_allocator,
    allocator_from_args,
    int_arg,
    scenario_from_args,
)


def add_parser(commands, argv: list[str]) -> None:
    parser = commands.add_parser(
        "decide",
        help="one joint action for a state given as JSON (for a cell's controller)",
        description="Read a state (the JSON of ConveyorState.to_dict, or of TeamState.to_dict "
        "with --humans / --robots) from STATE or standard input and print the allocator's "
        "joint action as one JSON object. With mcts, --time-limit S answers within about S "
        "seconds.",
    )
    parser.add_argument("state", metavar="STATE", nargs="?", default="-",
                        help="a JSON file, or - for standard input (default -)")  # fmt: skip
    parser.add_argument("--seed", type=int_arg, default=0, help="the allocator's seed (default 0)")
    add_scenario_and_allocator(parser, argv, default="mcts")
    parser.set_defaults(handler=run)


def _read_state(path: str) -> dict:
    try:
        text = sys.stdin.read() if path == "-" else Path(path).read_text(encoding="utf-8")
    except OSError as err:
        raise CliError(f"STATE: cannot read {path!r} ({err.strerror})") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as err:
        raise CliError(f"STATE: not JSON ({err.msg} at line {err.lineno})") from None


def run(args: argparse.Namespace) -> int:
    config = scenario_from_args(args, teams=True)
    model = ConveyorModel(config)
    try:
        state = model.state_from_dict(_read_state(args.state))
    except ValueError as err:
        raise CliError(f"STATE: {err}") from None
    allocator = allocator_from_args(args, model, args.seed)
    tic = time.perf_counter()
    joint = allocator.act(state)
    seconds = round(time.perf_counter() - tic, 6)
    if model.is_pair:
        robot, human = joint
        answer = {"robot": model.action_name(robot), "human": model.action_name(human)}
    else:
        chosen = model.agent_actions(model.joint_action(joint))
        answer = {
            "actions": dict(zip(model.agent_names, map(model.action_name, chosen), strict=True))
        }
    answer["seconds"] = seconds
    stats = getattr(allocator, "last", None)
    if isinstance(stats, LookaheadStats):
        answer.update(_lookahead_answer(model, stats))
    elif stats is not None:
        answer["iterations"] = stats.iterations
        if model.is_pair:
            answer["best"] = [
                {"robot": r, "human": h, "visits": v, "mean_return": round(m, 4)}
                for r, h, v, m in stats.best
            ]
        else:
            answer["best"] = [
                {
                    "actions": dict(zip(model.agent_names, actions, strict=True)),
                    "visits": v,
                    "mean_return": round(m, 4),
                }
                for actions, v, m in stats.best
            ]
    print(json.dumps(answer))
    return 0


def _lookahead_answer(model: ConveyorModel, stats: LookaheadStats) -> dict:
    """The lookahead's reasons: the joint actions deepened, and the best by one-step value
    with their two-step values (none where not deepened; a team's one entry)."""

    def value(v: float) -> float | None:
        return None if math.isnan(v) else round(v, 4)

    if model.is_pair:
        best = [
            {"robot": r, "human": h, "one_step": value(one), "two_step": value(two)}
            for r, h, one, two in stats.best
        ]
    else:
        best = [
            {
                "actions": dict(zip(model.agent_names, row[:-2], strict=True)),
                "one_step": value(row[-2]),
                "two_step": value(row[-1]),
            }
            for row in stats.best
        ]
    return {"deepened": stats.deepened, "best": best}
