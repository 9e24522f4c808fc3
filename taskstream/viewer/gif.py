"""The viewer's frames as an animated GIF (Pillow): one frame a step, step 0 first.

The same picture as the page: the grid of docs/scenario.md (render.py's grid_position),
the boxes, the human (red disc) and the robot (blue square), a small square on an
agent that carries a box; under it the step, the joint action, the events, the
reward and the running total. Two trials (a comparison) are drawn side by side. A
team's (a trace of version 2) is drawn alike, each agent in its colour with its label
(H0, R1, ...) and its home on a floor row of its own.
"""

from __future__ import annotations

from pathlib import Path

from PIL import Image, ImageDraw, ImageFont

from .html import layout, parting_step
from .trace import Trial

CELL, LEFT, TOP, TEXT = 56, 58, 34, 116
INK, MUTED, LINE = (29, 36, 48), (107, 114, 128), (213, 217, 224)
BELT, BOX, PANEL = (230, 226, 214), (183, 131, 63), (246, 247, 249)
HUMAN, ROBOT = (217, 83, 79), (47, 111, 181)
BAD = {"human_failed", "drift", "robot_error", "collision", "box_lost"}
NAMES = {"human_home": "human home", "drop": "drop-off", "robot_home": "robot home", "rest": "rest"}


def _font(size: int):
    try:
        return ImageFont.load_default(size)
    except TypeError:  # Pillow < 10.1: one bitmap size
        return ImageFont.load_default()


def _state(trial: Trial, k: int) -> dict:
    return trial.steps[0]["state"] if k == 0 else trial.steps[k - 1]["next_state"]


def _rgb(colour: str) -> tuple[int, int, int]:
    return tuple(int(colour[i : i + 2], 16) for i in (1, 3, 5))


def _agents(s: dict, grid: dict) -> list[dict]:
    """Every agent of a state, either version, humans first: its label, kind, colour,
    grid square and load (the page's `agentsOf`)."""
    if not grid.get("team"):
        return [
            {"label": "H", "kind": "human", "colour": HUMAN, "at": _square(s["human"]["pos"], grid,
             grid["places"]["human_home"]), "has_box": s["human"]["has_box"]},
            {"label": "R", "kind": "robot", "colour": ROBOT, "at": _square(s["robot"]["pos"], grid,
             grid["places"]["robot_home"]), "has_box": s["robot"]["has_box"]},
        ]  # fmt: skip
    out = []
    for kind in ("human", "robot"):
        for a in (a for a in grid["agents"] if a["kind"] == kind):
            own = s[kind + "s"][a["index"]]
            out.append(
                {
                    "label": a["label"],
                    "kind": kind,
                    "colour": _rgb(a["colour"]),
                    "at": _square(own["pos"], grid, a["home"]),
                    "has_box": own["has_box"],
                }
            )
    return out


def _square(pos, grid: dict, home) -> tuple[int, int]:
    if isinstance(pos, int):
        return pos, 1
    if pos == "home":
        return tuple(home)
    if pos in grid["places"]:
        return tuple(grid["places"][pos])
    return (max(0, grid["n"] - 2), 3) if pos == "rest" else tuple(home)


def _spread(k: int, m: int) -> tuple[float, float, float]:
    """The k-th of m agents on one square: (dx, dy, scale), so all of them show."""
    if m <= 1:
        return 0.0, 0.0, 1.0
    if m == 2:
        return (11.0 if k else -11.0), 0.0, 1.0
    if m <= 4:
        return (12.0 if k % 2 else -12.0), (-11.0 if k < 2 else 11.0), 0.7
    cols = -(-m // 2)
    return ((k % cols) - (cols - 1) / 2) * 14.0, (-11.0 if k < cols else 11.0), 0.45


def _wrapped(d: ImageDraw.ImageDraw, text: str, font, width: int, most: int) -> list[str]:
    """`text` in at most `most` lines of `width` pixels, broken after commas."""
    lines, line = [], ""
    for word in text.split(", "):
        trial = f"{line}, {word}" if line else word
        if line and d.textlength(trial, font=font) > width:
            lines.append(line + ",")
            line = word
        else:
            line = trial
    lines.append(line)
    if len(lines) > most:
        lines = lines[: most - 1] + [lines[most - 1].rstrip(",") + ", ..."]
    return lines


def _panel(trial: Trial, k: int, grid: dict, title: str, parted: int | None) -> Image.Image:
    n = grid["n"]
    team = bool(grid.get("team"))
    rows = 3 + grid.get("floor_rows", 1)
    # a team's actions and events may take two lines each; its text starts below the floor
    text = TEXT + (2 * 19 + 12 if team else 0)
    width, height = LEFT + n * CELL + 12, TOP + rows * CELL + text
    image = Image.new("RGB", (max(width, 360), height), "white")
    d = ImageDraw.Draw(image)
    small, font, big = _font(11), _font(13), _font(16)
    d.text((8, 6), title, fill=(160, 90, 0) if parted else INK, font=font)
    for row, label in ((0, "belt"), (1, "pickup"), (3, "floor")):
        d.text((6, TOP + row * CELL + CELL // 2 - 7), label, fill=MUTED, font=small)

    def box(col, row, inset):
        x, y = LEFT + col * CELL, TOP + row * CELL
        return (x + inset, y + inset, x + CELL - inset, y + CELL - inset)

    for j in range(n):
        d.rectangle(box(j, 0, 2), fill=BELT, outline=(201, 194, 173))
        d.rounded_rectangle(box(j, 1, 6), radius=6, outline=(201, 194, 173))
    places = [(NAMES[name], c, r) for name, (c, r) in grid["places"].items()]
    places += [(a["label"] + " home", *a["home"]) for a in grid.get("agents", ())]
    for label, c, r in places:
        d.rounded_rectangle(box(c, r, 3), radius=4, fill=PANEL, outline=LINE)
        x0, _, x1, y1 = box(c, r, 3)
        d.text(((x0 + x1) / 2, y1 - 3), label, fill=INK, font=small, anchor="md")
    s = _state(trial, min(k, len(trial.steps)))
    for j, bit in enumerate(s["belt"]):
        if bit:
            d.rounded_rectangle(box(j, 0, 15), radius=3, fill=BOX, outline=(123, 85, 35))
    agents = _agents(s, grid)
    groups: dict[tuple[int, int], list[dict]] = {}
    for agent in agents:
        groups.setdefault(agent["at"], []).append(agent)
    for (c, r), group in groups.items():
        for at, agent in enumerate(group):
            dx, dy, scale = _spread(at, len(group))
            x = LEFT + c * CELL + CELL // 2 + dx
            y = TOP + r * CELL + CELL // 2 - (6 if r >= 3 else 0) + dy
            size = 15 * scale if agent["kind"] == "human" else 14 * scale
            shape = (x - size, y - size, x + size, y + size)
            if agent["kind"] == "human":
                d.ellipse(shape, fill=agent["colour"])
            else:
                d.rounded_rectangle(shape, radius=max(1, int(4 * scale)), fill=agent["colour"])
            label = big if not team else _font(max(7, round(12 * scale)))
            d.text((x, y), agent["label"], fill="white", font=label, anchor="mm")
            if agent["has_box"]:
                d.rectangle(
                    (x + 7 * scale, y - 20 * scale, x + 18 * scale, y - 9 * scale),
                    fill=BOX,
                    outline="white",
                )
    y = TOP + rows * CELL + (2 if team else -10)
    step = trial.steps[k - 1] if 0 < k <= len(trial.steps) else None
    bad = MUTED
    if step is None:
        lines = [(f"step {min(k, len(trial.steps))} of {len(trial.steps)}: the start", INK)]
    elif team:
        joint = ", ".join(
            f"{a['label']} {step['actions'][a['name']]}" for a in grid["agents"]
        )  # fmt: skip
        said = [f"{_event_words(e, grid)}" for e in step["events"]]
        bad = HUMAN if any(_is_bad(e) for e in step["events"]) else MUTED
        lines = [(line, INK) for line in _wrapped(d, f"step {k}: {joint}", font, width - 16, 2)]
        lines.append(
            (
                f"reward {step['reward']:+.2f}   total {step['total']:.2f}   "
                f"packed {s['packed']}   missed {s['missed']}",
                INK,
            )
        )
        events = ", ".join(said) or "nothing of note"
        lines += [(line, bad) for line in _wrapped(d, events, font, width - 16, 2)]
    else:
        lines = [
            (
                f"step {k} of {len(trial.steps)}: robot {step['robot_action']}, "
                f"human {step['human_action']}",
                INK,
            ),  # fmt: skip
            (
                f"reward {step['reward']:+.2f}   total {step['total']:.2f}   "
                f"packed {s['packed']}   missed {s['missed']}",
                INK,
            ),  # fmt: skip
            (
                ", ".join(e.replace("_", " ") for e in step["events"]) or "nothing of note",
                HUMAN if BAD & set(step["events"]) else MUTED,
            ),  # fmt: skip
        ]
    if team:
        tired = "   ".join(f"H{i} {h['tiredness']:.3f}" for i, h in enumerate(s["humans"]))
        lines.append((f"tiredness {tired}", MUTED))
    else:
        lines.append((f"tiredness {s['human']['tiredness']:.3f}", MUTED))
    if parted:
        lines.append((f"the paths parted at step {parted}", (160, 90, 0)))
    for text, color in lines:
        d.text((8, y), text, fill=color, font=font)
        y += 19
    return image


def _event_words(event: str, grid: dict) -> str:
    """A team's event as the page says it: "H1 failed", "box lost"."""
    name, _, kind = event.rpartition(":")
    labels = {a["name"]: a["label"] for a in grid["agents"]}
    return (labels[name] + " " if name else "") + kind.replace("_", " ")


def _is_bad(event: str) -> bool:
    return event.rpartition(":")[2] in BAD | {"failed", "yielded"}


def frames(trials: list[Trial]) -> list[Image.Image]:
    """One image a step (0 .. the longest trial's steps), the trials side by side."""
    from ..conveyor import ConveyorConfig

    config = ConveyorConfig.from_dict(trials[0].header["config"])
    grid = layout(config, team=trials[0].is_team)
    part = parting_step(trials)
    horizon = max(len(t.steps) for t in trials)
    out = []
    for k in range(horizon + 1):
        panels = []
        for i, trial in enumerate(trials):
            lead = f"{'AB'[i]}: " if len(trials) > 1 else ""
            parted = part if part is not None and k >= part else None
            panels.append(_panel(trial, k, grid, lead + trial.label, parted))
        image = Image.new("RGB", (sum(p.width for p in panels), panels[0].height), "white")
        x = 0
        for p in panels:
            image.paste(p, (x, 0))
            x += p.width
        out.append(image)
    return out


def write_gif(trials: list[Trial], path: str | Path, *, seconds_per_step: float = 0.7) -> Path:
    """Write the trials' frames as an animated GIF that loops."""
    images = frames(trials)
    path = Path(path)
    images[0].save(
        path,
        save_all=True,
        append_images=images[1:],
        duration=int(seconds_per_step * 1000),
        loop=0,
        optimize=True,
    )
    return path
