"""The viewer page: one self-contained HTML file (script, styles and data inline).

`write_html(trials, path)` draws one trial, or two side by side (a comparison, with
the step where their paths part marked). The page is `page.html` with `viewer.css`,
`viewer.js` and the trials' JSON (the trace format of docs/viewer.md) put in place.
A pair's trace (version 1) and a team's (version 2) are drawn by the same script, from
the layout below: a team's names every agent, its label, its colour and its home.
"""

from __future__ import annotations

import html
import json
from pathlib import Path

from ..conveyor import ConveyorConfig
from ..conveyor.render import grid_position
from ..conveyor.team import agent_names
from .trace import Trial

HERE = Path(__file__).parent

#: Each agent's colour: human_i the i-th of HUMAN_COLOURS, robot_j the j-th of
#: ROBOT_COLOURS (warm for humans, cool for robots); a pair's are the first of each.
HUMAN_COLOURS = ("#d9534f", "#e08a1e", "#a8459b", "#8a5a2b")
ROBOT_COLOURS = ("#2f6fb5", "#1f9a8a", "#5b4fc9", "#4f7a28")


def layout(config: ConveyorConfig, *, team: bool | None = None) -> dict:
    """Where the places are drawn: render.py's grid, with the rest location if shared.
    A team's (`team`, by default `config.has_team_block`: the trials of version 2) adds
    every agent, with human_i's home at (0, 3 + i) and robot_j's at (n - 1, 3 + j), the
    floor rows they need, and the rest location wherever an agent can stand there."""
    team = config.has_team_block if team is None else team
    if not team:
        names = ["human_home", "drop", "robot_home"]
        if config.rest_location == "shared":
            names.append("rest")
        return {
            "n": config.n,
            "max_tiredness": config.max_tiredness,
            "places": {name: list(grid_position(name, config.n)) for name in names},
        }
    n = config.n
    places = {"drop": list(grid_position("drop", n))}
    if config.robot_uses_rest:  # the rules' shared rest, or where a conflict sends one
        places["rest"] = list(grid_position("rest", n))
    agents = []
    for name in agent_names(config.humans, config.robots):
        kind, index = name.split("_")[0], int(name.split("_")[1])
        human = kind == "human"
        agents.append(
            {
                "name": name,
                "kind": kind,
                "index": index,
                "label": ("H" if human else "R") + str(index),
                "colour": (HUMAN_COLOURS if human else ROBOT_COLOURS)[index],
                "home": [0 if human else n - 1, 3 + index],
                "max_tiredness": config.human_of(index).max_tiredness if human else None,
            }
        )
    return {
        "n": n,
        "max_tiredness": max(a["max_tiredness"] or 0 for a in agents),
        "places": places,
        "team": True,
        "floor_rows": max(config.humans, config.robots),
        "agents": agents,
    }


def joint_action(step: dict):
    """A step's joint action, either version: (robot, human), or the actions by name."""
    if "actions" in step:
        return step["actions"]
    return step["robot_action"], step["human_action"]


def parting_step(trials: list[Trial]) -> int | None:
    """The first step at which the trials' joint actions (or states) differ, if any."""
    if len(trials) < 2:
        return None
    first, *others = trials
    for k, step in enumerate(first.steps, start=1):
        for other in others:
            if k > len(other.steps):
                return k
            theirs = other.steps[k - 1]
            if (joint_action(step), step["state"]) != (joint_action(theirs), theirs["state"]):
                return k
    return None


def check_same_scenario(trials: list[Trial]) -> None:
    """Trials drawn together must share the config, the arrivals and the seed (and so
    the trace's version)."""
    first = trials[0].header
    for other in trials[1:]:
        for key in ("config", "arrivals", "seed", "version"):
            if other.header[key] != first[key]:
                raise ValueError(
                    f"trials: {key} differs between {trials[0].label!r} and {other.label!r}; "
                    "allowed: trials of the same scenario and seed"
                )


def page(trials: list[Trial], *, title: str | None = None, start: int = 0) -> str:
    """The HTML text of the viewer of `trials` (one, or several of the same scenario)."""
    if not trials:
        raise ValueError("trials: none; allowed: one trial or more")
    check_same_scenario(trials)
    horizon = max(len(t.steps) for t in trials)
    if not isinstance(start, int) or not 0 <= start <= horizon:
        raise ValueError(f"step: got {start!r}; allowed: an integer 0 .. {horizon}")
    header = trials[0].header
    config = ConveyorConfig.from_dict(header["config"])
    labels = " vs ".join(t.label for t in trials)
    title = title or f"taskstream trial: {labels}"
    team = trials[0].is_team
    size = f"{config.humans} + {config.robots} (humans + robots), " if team else ""
    subtitle = (
        f"{size}n = {config.n}, arrivals {header['arrivals']}, seed {header['seed']}, "
        f"{horizon} steps"
        + (f", preset {header['allocator']['preset']}" if header["allocator"].get("preset") else "")
        + ". Dashed rings: where the step's actions sent each agent. Keys: ← → step, space "
        "play/pause; #step=K in the address opens step K."
    )
    data = {
        "trials": [t.to_json() for t in trials],
        "layout": layout(config, team=team),
        "parting": parting_step(trials),
        "start": start,
    }
    text = json.dumps(data, separators=(",", ":")).replace("</", "<\\/")
    filled = (HERE / "page.html").read_text(encoding="utf-8")
    for key, value in (
        ("__STYLE__", (HERE / "viewer.css").read_text(encoding="utf-8")),
        ("__SCRIPT__", (HERE / "viewer.js").read_text(encoding="utf-8")),
        ("__TITLE__", html.escape(title)),
        ("__SUBTITLE__", html.escape(subtitle)),
        ("__DATA__", text),
    ):
        filled = filled.replace(key, value)
    return filled


def write_html(trials: list[Trial], path: str | Path, **kwargs) -> Path:
    """Write the viewer page of `trials` to `path`."""
    path = Path(path)
    path.write_text(page(trials, **kwargs), encoding="utf-8")
    return path
