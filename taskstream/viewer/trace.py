"""A trial's trace as JSON lines: the format the viewer reads (docs/viewer.md).

One header line (`"format": "taskstream-trace"`: the config, the arrivals, the seed,
the allocator), then one object per step: the state before, the joint action, the
next state, the reward, the events and the allocator's root statistics (MCTS) or
null. A file may hold several trials, each a header followed by its steps: a
comparison is two.

Version 1 is a pair's (`robot_action`, `human_action`, states with `human` and
`robot`); version 2 a team's (`actions` by agent name, states with lists `humans` and
`robots`, events per agent), written for every trial run on the team's path: a team,
or a pair whose agents have traits of their own.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from ..conveyor import ConveyorConfig, ConveyorModel, ConveyorState, action_names
from ..conveyor.team import agent_names
from ..conveyor.team_state import TeamState
from ..episode import TeamTraceStep, TrialRecord, run_episode

FORMAT = "taskstream-trace"
VERSION = 1
"""A pair's trace."""
TEAM_VERSION = 2
"""A team's trace (or a pair's with traits of its own: the team's path)."""

#: Events in the order the viewer lists them; "drift" and "robot_error" are derived
#: from the action and where the agent landed, the others are StepInfo's flags.
EVENTS = (
    "human_failed",
    "drift",
    "robot_error",
    "collision",
    "box_lost",
    "arrived",
    "human_picked",
    "robot_picked",
    "human_delivered",
    "robot_delivered",
    "human_rested",
)
HEADER_KEYS = {"format", "version", "config", "arrivals", "seed", "allocator", "steps"}
STEP_KEYS = {"step", "state", "robot_action", "human_action", "next_state", "reward"}
STEP_KEYS_ALL = STEP_KEYS | {"events", "root", "total"}
TEAM_STEP_KEYS = {"step", "state", "actions", "next_state", "reward"}
TEAM_STEP_KEYS_ALL = TEAM_STEP_KEYS | {"events", "root", "total"}

#: A team's events (version 2): `agent:kind` for each agent's, in this order of kinds
#: and then of agents (`agent_names`), and the two of the whole step in their place.
#: "drift" and "robot_error" are derived as the pair's are; the others are TeamStepInfo's.
TEAM_EVENTS = (
    "failed",
    "drift",
    "robot_error",
    "yielded",
    "box_lost",
    "arrived",
    "picked",
    "delivered",
    "rested",
)
STEP_EVENTS = ("box_lost", "arrived")
"""The team's events of the step as a whole, named without an agent."""
AGENT_EVENTS = {
    "human": ("failed", "drift", "yielded", "picked", "delivered", "rested"),
    "robot": ("robot_error", "yielded", "picked", "delivered"),
}
"""The kinds of event each kind of agent can have."""


class TraceFormatError(ValueError):
    """A trace file that is not the documented format; the message is one line."""


@dataclass
class Trial:
    """One trial as the viewer sees it: its header and its steps (plain JSON values)."""

    header: dict
    steps: list[dict] = field(default_factory=list)

    @property
    def label(self) -> str:
        return self.header["allocator"].get("label") or self.header["allocator"]["name"]

    @property
    def is_team(self) -> bool:
        """Whether the steps are a team's (version 2): actions by agent name."""
        return self.header.get("version") == TEAM_VERSION

    def to_json(self) -> dict:
        return {"header": self.header, "steps": self.steps}


class RootRecorder:
    """Wraps an allocator to keep `allocator.last.best` after each `act` (MCTS's root).
    With `names` (the team's agents, `model.agent_names`) each entry is a team trace's:
    the actions by agent name."""

    def __init__(self, allocator, names: tuple[str, ...] | None = None) -> None:
        self.allocator = allocator
        self.names = names
        self.observes = bool(getattr(allocator, "observes", False))
        """Passed on: an allocator for the hidden human is handed observations."""
        self.roots: list[list[dict] | None] = []

    def reset(self, seed=None) -> None:
        self.roots = []
        if callable(getattr(self.allocator, "reset", None)):
            self.allocator.reset(seed)

    def act(self, state):
        joint = self.allocator.act(state)
        stats = getattr(self.allocator, "last", None)
        best = getattr(stats, "best", None)
        self.roots.append(None if best is None else [self._entry(e) for e in best])
        return joint

    def _entry(self, entry) -> dict:
        if self.names is None:
            r, h, v, m = entry
            return {"robot": r, "human": h, "visits": int(v), "mean_return": round(float(m), 4)}
        # a team's (every action in the names' order, visits, mean); a pair with traits of
        # its own keeps the pair's (robot, human, visits, mean), robot_0 before human_0 too
        *actions, v, m = entry
        if len(actions) == 1 and not isinstance(actions[0], str):
            actions = list(actions[0])
        return {
            "actions": dict(zip(self.names, actions, strict=True)),
            "visits": int(v),
            "mean_return": round(float(m), 4),
        }

    def __repr__(self) -> str:
        return repr(self.allocator)


def events_of(step) -> list[str]:
    """The names of what happened in a `TraceStep` (see EVENTS)."""
    info = step.info
    happened = {name for name, value in vars(info).items() if value}
    if step.human_action.startswith("goto_") and step.human_action != "goto_drop":
        target = int(step.human_action[5:])
        if not info.human_failed and step.next_state.human.pos != target:
            happened.add("drift")
    if step.robot_action.startswith("goto_") and step.robot_action != "goto_drop":
        target = int(step.robot_action[5:])
        if not info.collision and step.next_state.robot.pos != target:
            happened.add("robot_error")
    return [name for name in EVENTS if name in happened]


def team_events_of(step: TeamTraceStep, names: tuple[str, ...]) -> list[str]:
    """The events of a `TeamTraceStep` (see TEAM_EVENTS): `human_1:failed`, `box_lost`, ..."""
    info = step.info
    after = _team_state(step.next_state)
    happened: set[str] = {e for e in STEP_EVENTS if getattr(info, e)}
    for name in names:
        kind, i = name.split("_")[0], int(name.split("_")[1])
        for event in ("picked", "delivered", "rested", "failed", "yielded"):
            flags = getattr(info, f"{kind}_{event}", None)
            if flags is not None and flags[i]:
                happened.add(f"{name}:{event}")
        action = step.actions[name]
        if action.startswith("goto_") and action != "goto_drop":
            landed = (after.humans if kind == "human" else after.robots)[i].pos
            stopped = {f"{name}:failed", f"{name}:yielded"} & happened
            if not stopped and landed != int(action[5:]):
                happened.add(f"{name}:{'drift' if kind == 'human' else 'robot_error'}")
    order = []
    for event in TEAM_EVENTS:
        if event in STEP_EVENTS:
            order += [event] if event in happened else []
        else:
            order += [f"{n}:{event}" for n in names if f"{n}:{event}" in happened]
    return order


def _team_state(state) -> TeamState:
    """A team trace's state: a pair's (a pair with traits of its own) as a team of one and one."""
    return TeamState.from_pair(state) if isinstance(state, ConveyorState) else state


def record_trial(
    model: ConveyorModel,
    allocator,
    arrivals: str,
    seed: int,
    *,
    name: str,
    options: dict | None = None,
    preset: str | None = None,
    label: str | None = None,
    trial: int = 0,
    prior=None,
) -> tuple[Trial, TrialRecord]:
    """Run one trial with its trace and root statistics; the Trial and the record.
    `trial` is the trial's index (a recorded stream's trial i runs on stream i mod k);
    `prior` the hidden human's, as `run_episode` takes it."""
    team = model.config.has_team_block  # run_episode's team path: a version 2 trace
    recorder = RootRecorder(allocator, model.agent_names if team else None)
    record = run_episode(model, recorder, arrivals, seed=seed, trace=True, trial=trial, prior=prior)
    trial = trial_from_record(
        model,
        record,
        arrivals,
        name=name,
        options=options,
        preset=preset,
        label=label,
        roots=recorder.roots,
    )
    return trial, record


def trial_from_record(
    model: ConveyorModel,
    record: TrialRecord,
    arrivals: str,
    *,
    name: str,
    options: dict | None = None,
    preset: str | None = None,
    label: str | None = None,
    roots: list | None = None,
) -> Trial:
    """The Trial of a record run with `trace=True`: version 2 where its steps are a team's
    (`TeamTraceStep`), else the pair's version 1."""
    if record.trace is None:
        raise ValueError("record: no trace; run the episode with trace=True")
    team = any(isinstance(step, TeamTraceStep) for step in record.trace)
    header = {
        "format": FORMAT,
        "version": TEAM_VERSION if team else VERSION,
        "config": model.config.to_dict(),
        "arrivals": arrivals if isinstance(arrivals, str) else repr(arrivals),
        "seed": record.seed,
        "allocator": {
            "name": name,
            "label": label or name,
            "options": dict(options or {}),
            "preset": preset,
        },
        "steps": len(record.trace),
        "total_reward": record.total_reward,
    }
    steps, total = [], 0.0
    for k, step in enumerate(record.trace, start=1):
        total += step.reward
        root = roots[k - 1] if roots and k - 1 < len(roots) else None
        if team:
            steps.append(
                {
                    "step": k,
                    "state": _team_state(step.state).to_dict(),
                    "actions": dict(step.actions),
                    "next_state": _team_state(step.next_state).to_dict(),
                    "reward": step.reward,
                    "total": total,
                    "events": team_events_of(step, model.agent_names),
                    "root": root,
                }
            )
            continue
        steps.append(
            {
                "step": k,
                "state": step.state.to_dict(),
                "robot_action": step.robot_action,
                "human_action": step.human_action,
                "next_state": step.next_state.to_dict(),
                "reward": step.reward,
                "total": total,
                "events": events_of(step),
                "root": root,
            }
        )
    return Trial(header, steps)


def write_trace(trials: list[Trial], path: str | Path) -> None:
    """Write trials as JSON lines: per trial, its header line and one line per step."""
    with open(path, "w", encoding="utf-8") as out:
        for trial in trials:
            out.write(json.dumps(trial.header, sort_keys=True) + "\n")
            for step in trial.steps:
                out.write(json.dumps(step, sort_keys=True) + "\n")


def read_trace(path: str | Path) -> list[Trial]:
    """Read and check a trace file; a TraceFormatError names the line and what is wrong."""
    try:
        lines = Path(path).read_text(encoding="utf-8").splitlines()
    except OSError as err:
        raise TraceFormatError(f"cannot read {str(path)!r} ({err.strerror})") from None
    except UnicodeDecodeError:
        raise TraceFormatError(f"{path}: not a text file; allowed: JSON lines") from None
    trials: list[Trial] = []
    for number, text in enumerate(lines, start=1):
        if not text.strip():
            continue
        where = f"{path}, line {number}"
        try:
            obj = json.loads(text)
        except json.JSONDecodeError as err:
            raise TraceFormatError(f"{where}: not JSON ({err.msg})") from None
        if not isinstance(obj, dict):
            raise TraceFormatError(f"{where}: got {type(obj).__name__}; allowed: an object")
        if "format" in obj:
            trials.append(Trial(_check_header(obj, where)))
        elif not trials:
            raise TraceFormatError(
                f'{where}: the first line must be a header with "format": "{FORMAT}"'
            )
        else:
            trials[-1].steps.append(_check_step(obj, trials[-1], where))
    if not trials:
        raise TraceFormatError(f"{path}: empty; allowed: a header line, then one line a step")
    for trial in trials:
        trial.header.setdefault("total_reward", sum(s["reward"] for s in trial.steps))
        if len(trial.steps) != trial.header["steps"]:
            raise TraceFormatError(
                f"{path}: a trial announces {trial.header['steps']} steps but has "
                f"{len(trial.steps)}"
            )
    return trials


def _check_header(obj: dict, where: str) -> dict:
    if obj.get("format") != FORMAT:
        raise TraceFormatError(f"{where}: format {obj.get('format')!r}; allowed: {FORMAT!r}")
    if obj.get("version") not in (VERSION, TEAM_VERSION):
        raise TraceFormatError(
            f"{where}: version {obj.get('version')!r}; allowed: {VERSION} (a pair's) or "
            f"{TEAM_VERSION} (a team's)"
        )
    missing = HEADER_KEYS - set(obj)
    if missing:
        raise TraceFormatError(f"{where}: header lacks {', '.join(sorted(missing))}")
    try:
        config = ConveyorConfig.from_dict(obj["config"])
    except (TypeError, ValueError) as err:
        raise TraceFormatError(f"{where}: config: {err}") from None
    if obj["version"] == VERSION and not config.is_pair:
        raise TraceFormatError(
            f"{where}: version 1 with {config.humans} humans and {config.robots} robots; "
            f"allowed: version 1 for a pair, {TEAM_VERSION} for a team"
        )
    allocator = obj["allocator"]
    if not isinstance(allocator, dict) or not isinstance(allocator.get("name"), str):
        raise TraceFormatError(f"{where}: allocator: allowed: an object with a 'name'")
    allocator.setdefault("label", allocator["name"])
    allocator.setdefault("options", {})
    steps = obj["steps"]
    if not isinstance(steps, int) or isinstance(steps, bool) or steps < 1:
        raise TraceFormatError(f"{where}: steps: got {steps!r}; allowed: an integer >= 1")
    obj["config"] = config.to_dict()
    return obj


def _check_step(obj: dict, trial: Trial, where: str) -> dict:
    if trial.is_team:
        return _check_team_step(obj, trial, where)
    missing, extra = STEP_KEYS - set(obj), set(obj) - STEP_KEYS_ALL
    if missing or extra:
        raise TraceFormatError(
            f"{where}: step lacks {sorted(missing)}, unknown {sorted(extra)}; "
            f"allowed keys: {sorted(STEP_KEYS_ALL)}"
        )
    expected = len(trial.steps) + 1
    if obj["step"] != expected:
        raise TraceFormatError(f"{where}: step {obj['step']!r}; expected {expected}")
    config = ConveyorConfig.from_dict(trial.header["config"])
    for key in ("state", "next_state"):
        try:
            ConveyorState.from_dict(obj[key], config)
        except (TypeError, ValueError, KeyError) as err:
            raise TraceFormatError(f"{where}: {key}: {err}") from None
    names = action_names(config.n)
    for key in ("robot_action", "human_action"):
        if obj[key] not in names:
            raise TraceFormatError(f"{where}: {key}: got {obj[key]!r}; allowed: an action name")
    if not isinstance(obj["reward"], (int, float)) or isinstance(obj["reward"], bool):
        raise TraceFormatError(f"{where}: reward: got {obj['reward']!r}; allowed: a number")
    events = obj.setdefault("events", [])
    unknown = [e for e in events if e not in EVENTS] if isinstance(events, list) else [events]
    if unknown:
        raise TraceFormatError(f"{where}: events: unknown {unknown}; allowed: {', '.join(EVENTS)}")
    obj.setdefault("root", None)
    previous = trial.steps[-1]["total"] if trial.steps else 0.0
    obj.setdefault("total", previous + obj["reward"])
    return obj


def _check_team_step(obj: dict, trial: Trial, where: str) -> dict:
    """`_check_step` for version 2: the team's state, actions by name, events per agent."""
    missing, extra = TEAM_STEP_KEYS - set(obj), set(obj) - TEAM_STEP_KEYS_ALL
    if missing or extra:
        raise TraceFormatError(
            f"{where}: step lacks {sorted(missing)}, unknown {sorted(extra)}; "
            f"allowed keys: {sorted(TEAM_STEP_KEYS_ALL)}"
        )
    expected = len(trial.steps) + 1
    if obj["step"] != expected:
        raise TraceFormatError(f"{where}: step {obj['step']!r}; expected {expected}")
    config = ConveyorConfig.from_dict(trial.header["config"])
    for key in ("state", "next_state"):
        if not isinstance(obj[key], dict):
            raise TraceFormatError(f"{where}: {key}: got {obj[key]!r}; allowed: an object")
        try:
            TeamState.from_dict(obj[key], config)
        except (TypeError, ValueError, KeyError) as err:
            raise TraceFormatError(f"{where}: {key}: {err}") from None
    names = agent_names(config.humans, config.robots)
    _check_actions(obj["actions"], names, config.n, f"{where}: actions")
    if not isinstance(obj["reward"], (int, float)) or isinstance(obj["reward"], bool):
        raise TraceFormatError(f"{where}: reward: got {obj['reward']!r}; allowed: a number")
    events = obj.setdefault("events", [])
    allowed = team_event_names(names)
    if isinstance(events, list):
        unknown = [e for e in events if not isinstance(e, str) or e not in allowed]
    else:
        unknown = [events]
    if unknown:
        raise TraceFormatError(
            f"{where}: events: unknown {unknown}; allowed: {', '.join(STEP_EVENTS)} or "
            f"AGENT:KIND, a human's kind among {', '.join(AGENT_EVENTS['human'])}, a robot's "
            f"among {', '.join(AGENT_EVENTS['robot'])}"
        )
    root = obj.setdefault("root", None)
    if root is not None:
        if not isinstance(root, list):
            raise TraceFormatError(f"{where}: root: got {root!r}; allowed: a list or null")
        for at, entry in enumerate(root):
            _check_root_entry(entry, names, config.n, f"{where}: root[{at}]")
    previous = trial.steps[-1]["total"] if trial.steps else 0.0
    obj.setdefault("total", previous + obj["reward"])
    return obj


def team_event_names(names: tuple[str, ...]) -> set[str]:
    """Every event a team of these agents can have (TEAM_EVENTS, `agent:kind`)."""
    allowed = set(STEP_EVENTS)
    for name in names:
        allowed |= {f"{name}:{kind}" for kind in AGENT_EVENTS[name.split("_")[0]]}
    return allowed


def _check_actions(actions, names: tuple[str, ...], n: int, where: str) -> None:
    if not isinstance(actions, dict):
        raise TraceFormatError(
            f"{where}: got {actions!r}; allowed: an object from each agent's name to its action"
        )
    missing = [a for a in names if a not in actions]
    unknown = sorted(str(a) for a in actions if a not in names)
    if missing or unknown:
        raise TraceFormatError(
            f"{where}: missing {missing}, unknown {unknown}; allowed: every agent once "
            f"({', '.join(names)})"
        )
    allowed = action_names(n)
    for name in names:
        if actions[name] not in allowed:
            raise TraceFormatError(
                f"{where}: {name}: got {actions[name]!r}; allowed: an action name"
            )


def _check_root_entry(entry, names: tuple[str, ...], n: int, where: str) -> None:
    keys = {"actions", "visits", "mean_return"}
    if not isinstance(entry, dict) or set(entry) != keys:
        got = sorted(map(str, entry)) if isinstance(entry, dict) else type(entry).__name__
        raise TraceFormatError(
            f"{where}: got {got}; allowed: an object with keys actions, visits, mean_return"
        )
    _check_actions(entry["actions"], names, n, f"{where}.actions")
    visits, mean = entry["visits"], entry["mean_return"]
    if not isinstance(visits, int) or isinstance(visits, bool) or visits < 0:
        raise TraceFormatError(f"{where}.visits: got {visits!r}; allowed: an integer >= 0")
    if not isinstance(mean, (int, float)) or isinstance(mean, bool):
        raise TraceFormatError(f"{where}.mean_return: got {mean!r}; allowed: a number")
