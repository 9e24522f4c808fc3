"""The viewer's frames as an animated GIF (Pillow): one frame a step, step 0 first.

The same picture as the page: the grid of docs/scenario.md (render.py's grid_position),
the boxes, the human (red disc) and the robot (blue square), a small square on an
agent that carries a box; under it the step, the joint action, the events, the
reward and the running total. Two trials (a comparison) are drawn side by side.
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


def _panel(trial: Trial, k: int, grid: dict, title: str, parted: int | None) -> Image.Image:
    n = grid["n"]
    width, height = LEFT + n * CELL + 12, TOP + 4 * CELL + TEXT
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
    for name, (c, r) in grid["places"].items():
        d.rounded_rectangle(box(c, r, 3), radius=4, fill=PANEL, outline=LINE)
        x0, _, x1, y1 = box(c, r, 3)
        d.text(((x0 + x1) / 2, y1 - 3), NAMES[name], fill=INK, font=small, anchor="md")
    s = _state(trial, min(k, len(trial.steps)))
    for j, bit in enumerate(s["belt"]):
        if bit:
            d.rounded_rectangle(box(j, 0, 15), radius=3, fill=BOX, outline=(123, 85, 35))
    shared = str(s["human"]["pos"]) == str(s["robot"]["pos"])
    for who, color, dx in (("human", HUMAN, -11), ("robot", ROBOT, 11)):
        agent = s[who]
        pos = agent["pos"]
        c, r = (pos, 1) if isinstance(pos, int) else grid["places"][pos]
        x = LEFT + c * CELL + CELL // 2 + (dx if shared else 0)
        y = TOP + r * CELL + CELL // 2 - (6 if r == 3 else 0)
        if who == "human":
            d.ellipse((x - 15, y - 15, x + 15, y + 15), fill=color)
        else:
            d.rounded_rectangle((x - 14, y - 14, x + 14, y + 14), radius=4, fill=color)
        d.text((x, y), who[0].upper(), fill="white", font=big, anchor="mm")
        if agent["has_box"]:
            d.rectangle((x + 7, y - 20, x + 18, y - 9), fill=BOX, outline="white")
    y = TOP + 4 * CELL - 10
    step = trial.steps[k - 1] if 0 < k <= len(trial.steps) else None
    if step is None:
        lines = [(f"step {min(k, len(trial.steps))} of {len(trial.steps)}: the start", INK)]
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
    lines.append((f"tiredness {s['human']['tiredness']:.3f}", MUTED))
    if parted:
        lines.append((f"the paths parted at step {parted}", (160, 90, 0)))
    for text, color in lines:
        d.text((8, y), text, fill=color, font=font)
        y += 19
    return image


def frames(trials: list[Trial]) -> list[Image.Image]:
    """One image a step (0 .. the longest trial's steps), the trials side by side."""
    from ..conveyor import ConveyorConfig

    grid = layout(ConveyorConfig.from_dict(trials[0].header["config"]))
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
