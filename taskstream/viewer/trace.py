"""A trial's trace as JSON lines: the format the viewer reads (docs/viewer.md).

One header line (`"format": "taskstream-trace"`: the config, the arrivals, the seed,
the allocator), then one object per step: the state before, the joint action, the
next state, the reward, the events and the allocator's root statistics (MCTS) or
null. A file may hold several trials, each a header followed by its steps: a
comparison is two.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from ..conveyor import ConveyorConfig, ConveyorModel, ConveyorState, action_names
from ..episode import TrialRecord, run_episode

FORMAT = "taskstream-trace"
VERSION = 1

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

    def to_json(self) -> dict:
        return {"header": self.header, "steps": self.steps}


class RootRecorder:
    """Wraps an allocator to keep `allocator.last.best` after each `act` (MCTS's root)."""

    def __init__(self, allocator) -> None:
        self.allocator = allocator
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
        self.roots.append(
            None
            if best is None
            else [
                {"robot": r, "human": h, "visits": int(v), "mean_return": round(float(m), 4)}
                for r, h, v, m in best
            ]
        )
        return joint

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
    recorder = RootRecorder(allocator)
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
    """The Trial of a record run with `trace=True`."""
    if record.trace is None:
        raise ValueError("record: no trace; run the episode with trace=True")
    header = {
        "format": FORMAT,
        "version": VERSION,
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
                "root": roots[k - 1] if roots and k - 1 < len(roots) else None,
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
    if obj.get("version") != VERSION:
        raise TraceFormatError(f"{where}: version {obj.get('version')!r}; allowed: {VERSION}")
    missing = HEADER_KEYS - set(obj)
    if missing:
        raise TraceFormatError(f"{where}: header lacks {', '.join(sorted(missing))}")
    try:
        config = ConveyorConfig.from_dict(obj["config"])
    except (TypeError, ValueError) as err:
        raise TraceFormatError(f"{where}: config: {err}") from None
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
