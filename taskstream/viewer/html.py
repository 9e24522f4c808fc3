"""The viewer page: one self-contained HTML file (script, styles and data inline).

`write_html(trials, path)` draws one trial, or two side by side (a comparison, with
the step where their paths part marked). The page is `page.html` with `viewer.css`,
`viewer.js` and the trials' JSON (the trace format of docs/viewer.md) put in place.
"""

from __future__ import annotations

import html
import json
from pathlib import Path

from ..conveyor import ConveyorConfig
from ..conveyor.render import grid_position
from .trace import Trial

HERE = Path(__file__).parent


def layout(config: ConveyorConfig) -> dict:
    """Where the places are drawn: render.py's grid, with the rest location if shared."""
    names = ["human_home", "drop", "robot_home"]
    if config.rest_location == "shared":
        names.append("rest")
    return {
        "n": config.n,
        "max_tiredness": config.max_tiredness,
        "places": {name: list(grid_position(name, config.n)) for name in names},
    }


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
            if (step["robot_action"], step["human_action"], step["state"]) != (
                theirs["robot_action"],
                theirs["human_action"],
                theirs["state"],
            ):
                return k
    return None


def check_same_scenario(trials: list[Trial]) -> None:
    """Trials drawn together must share the config, the arrivals and the seed."""
    first = trials[0].header
    for other in trials[1:]:
        for key in ("config", "arrivals", "seed"):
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
    subtitle = (
        f"n = {config.n}, arrivals {header['arrivals']}, seed {header['seed']}, "
        f"{horizon} steps"
        + (f", preset {header['allocator']['preset']}" if header["allocator"].get("preset") else "")
        + ". Dashed rings: where the step's actions sent each agent. Keys: ← → step, space "
        "play/pause; #step=K in the address opens step K."
    )
    data = {
        "trials": [t.to_json() for t in trials],
        "layout": layout(config),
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
