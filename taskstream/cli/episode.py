"""`taskstream episode`: one trial, drawn step by step; or two, compared, in a viewer.

With --html, --gif or --trace the trial goes to the episode viewer (docs/viewer.md)
instead of the terminal. --compare A B runs two allocators on the same trial (same
seed: the same boxes and draws). Each allocator flag applies to every compared
allocator that has that option; options written after a name, `mcts,iterations=100`,
apply to that one alone and override the flags. A team (--humans, --robots, per-agent
traits) is drawn too: in the viewer as a trace of version 2, in the terminal one line a
step.
"""

from __future__ import annotations

import argparse

from ..allocators import allocator_options
from ..conveyor import ConveyorModel
from ..viewer import TraceFormatError, read_trace, record_trial, write_html, write_trace
from .common import (
    CliError,
    add_scenario_and_allocator,
    allocator_from_args,
    file_error,
    flag_options,
    int_arg,
    parse_option_value,
    scenario_from_args,
)


def add_parser(commands, argv: list[str]) -> None:
    parser = commands.add_parser(
        "episode",
        help="play one trial step by step, drawn in the terminal or in a browser viewer",
        description="Play one trial and draw every step: the belt, the agents, the joint "
        "action and its reward; in the terminal, or with --html as a page that plays it "
        "in a browser (docs/viewer.md).",
        epilog="--compare A B: each allocator flag applies to every compared allocator that "
        "has that option; 'NAME,key=value,...' gives options to that allocator alone "
        "(they override the flags), e.g. --compare mcts,iterations=100 mcts,iterations=5000.",
    )
    parser.add_argument("--seed", type=int_arg, default=0, help="seed of the trial (default 0)")
    parser.add_argument(
        "--compare",
        nargs=2,
        metavar=("A", "B"),
        default=None,
        help="run two allocators on the same trial (instead of --allocator); each is a name "
        "or 'NAME,key=value,...'",
    )
    out = parser.add_argument_group("the episode viewer (docs/viewer.md)")
    out.add_argument("--html", metavar="FILE", help="write the trial as a self-contained web page")
    out.add_argument("--gif", metavar="FILE", help="write the same frames as an animated GIF")
    out.add_argument("--trace", metavar="FILE", help="write the trace as JSON lines")
    out.add_argument(
        "--replay",
        metavar="TRACE",
        help="draw the trial(s) of a trace file instead of running one",
    )
    out.add_argument(
        "--step", type=int_arg, default=0, help="the step the page opens at (default 0)"
    )
    names = [spec.split(",")[0] for spec in _pre_parse_compare(argv) or ()]
    add_scenario_and_allocator(parser, argv, default="heuristic", names=names or None)
    parser.set_defaults(handler=run)


def _pre_parse_compare(argv: list[str]) -> list[str] | None:
    probe = argparse.ArgumentParser(add_help=False)
    probe.add_argument("--compare", nargs=2, default=None)
    try:
        known, _ = probe.parse_known_args(argv)
    except SystemExit:  # reported by the full parse
        return None
    return known.compare


def _split(spec: str) -> tuple[str, dict[str, str]]:
    """'mcts,iterations=100,rollout=heuristic' -> ('mcts', {'iterations': '100', ...})."""
    name, *pairs = spec.split(",")
    inline = {}
    for pair in pairs:
        key, eq, value = pair.partition("=")
        if not eq or not key:
            raise CliError(f"--compare: got {spec!r}; allowed: NAME or NAME,key=value,...")
        inline[key.strip().replace("-", "_")] = value.strip()
    return name.strip(), inline


def _label(name: str, options: dict) -> str:
    shown = ", ".join(f"{k}={v}" for k, v in options.items())
    return f"{name} ({shown})" if shown else name


def run(args: argparse.Namespace) -> int:
    viewing = args.html or args.gif or args.trace
    if args.replay:
        if args.compare:
            raise CliError("--replay: draws the trials of its file; drop --compare")
        try:
            trials = read_trace(args.replay)
        except TraceFormatError as err:
            raise CliError(f"--replay: {err}") from None
        records = [None] * len(trials)
    else:
        model = ConveyorModel(scenario_from_args(args, teams=True))
        flags = flag_options(args)
        if args.compare:
            runs = []
            for spec in args.compare:
                name, inline = _split(spec)
                try:
                    accepted = allocator_options(name)
                except ValueError as err:
                    raise CliError(f"--compare: {err}") from None
                options = {k: v for k, v in flags.items() if k in accepted}
                options.update({k: parse_option_value(name, k, v) for k, v in inline.items()})
                given = {k: f"--compare {name},{k}={v}" for k, v in inline.items()}
                runs.append((name, options, given))
        else:
            runs = [(args.allocator, flags, {})]
        trials, records = [], []
        for name, options, given in runs:
            allocator = allocator_from_args(
                args, model, args.seed, name=name, options=options, given=given
            )
            try:
                trial, record = record_trial(
                    model, allocator, args.arrivals, args.seed, name=name, options=options,
                    preset=args.preset, label=_label(name, options),
                )  # fmt: skip
            except ValueError as err:
                raise CliError(str(err)) from None
            trials.append(trial)
            records.append(record)
        if not viewing and len(trials) == 1:
            if trials[0].is_team:
                _draw_team_in_terminal(trials[0], records[0])
            else:
                _draw_in_terminal(model, records[0])
            return 0
    horizon = max(len(t.steps) for t in trials)
    if not 0 <= args.step <= horizon:
        raise CliError(f"--step: got {args.step}; allowed: 0 .. {horizon} (the trial's steps)")
    _write(args, trials)
    return 0


def _write(args: argparse.Namespace, trials: list) -> None:
    from ..viewer.html import parting_step

    try:
        if args.trace:
            write_trace(trials, args.trace)
            print(f"trace: {args.trace}")
        if args.html:
            write_html(trials, args.html, start=args.step)
            print(f"viewer: {args.html}")
        if args.gif:
            from ..viewer.gif import write_gif

            write_gif(trials, args.gif)
            print(f"gif: {args.gif}")
    except OSError as err:
        raise file_error(err, "cannot write", "--trace, --html or --gif") from None
    except ValueError as err:
        raise CliError(str(err)) from None
    for letter, trial in zip("AB", trials, strict=False):
        lead = f"{letter}: " if len(trials) > 1 else ""
        print(f"{lead}{trial.label}: total reward {trial.header['total_reward']:.2f}")
    if len(trials) > 1:
        part = parting_step(trials)
        print("paths part at step " + str(part) if part else "the same joint action every step")


def _draw_in_terminal(model: ConveyorModel, record) -> None:
    print(model.render(model.initial_state()))
    for k, step in enumerate(record.trace, start=1):
        events = [name for name, happened in vars(step.info).items() if happened]
        print()
        print(
            f"step {k}: robot {step.robot_action}, human {step.human_action}  ->  "
            f"reward {step.reward:+.2f}" + (f"  ({', '.join(events)})" if events else "")
        )
        print(model.render(step.next_state))
    _print_totals(record)


def _draw_team_in_terminal(trial, record) -> None:
    """A team's trial as text (render.py draws a pair's grid): each step's actions, reward
    and events, then where every agent is."""

    def where(state: dict) -> str:
        agents = [(f"H{i}", h) for i, h in enumerate(state["humans"])]
        agents += [(f"R{j}", r) for j, r in enumerate(state["robots"])]
        belt = "".join("X" if bit else "." for bit in state["belt"])
        placed = "  ".join(f"{who} {a['pos']}{'*' if a['has_box'] else ''}" for who, a in agents)
        tired = " ".join(f"{h['tiredness']:.2f}" for h in state["humans"])
        return (
            f"  t={state['time_step']}  belt {belt}  packed={state['packed']}  "
            f"missed={state['missed']}  {placed}  tiredness {tired}"
        )

    print(where(trial.steps[0]["state"]))
    for step in trial.steps:
        actions = ", ".join(f"{name} {action}" for name, action in step["actions"].items())
        events = f"  ({', '.join(step['events'])})" if step["events"] else ""
        print(f"step {step['step']}: {actions}  ->  reward {step['reward']:+.2f}{events}")
        print(where(step["next_state"]))
    _print_totals(record)


def _print_totals(record) -> None:
    """The trial's last line: its totals, a pair's or a team's alike."""
    print()
    print(
        f"total reward {record.total_reward:.2f}, packed {record.packed}, missed {record.missed}, "
        f"arrived {record.arrived}, collisions {record.collisions}, "
        f"human failures {record.human_failures}, rests {record.human_rests} human + "
        f"{record.robot_rests} robot"
    )
