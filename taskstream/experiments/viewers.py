"""The report's links to the episode viewer: per allocator and scenario, a page of its
best, median and worst trial by total reward, each replayed from its stored seed
(only these trials are run again, so the store stays small). A team's trial is drawn
as a pair's is (a trace of version 2)."""

from __future__ import annotations

import re
import time
from pathlib import Path

from ..viewer import write_html
from ..viewer.replay import replay_row

PICKS = ("best", "median", "worst")


def picks(rows: tuple[dict, ...] | list[dict]) -> dict[str, dict]:
    """best / median / worst trial by total reward (ties: the lowest trial index)."""
    ranked = sorted(rows, key=lambda r: (-r["total_reward"], r["trial"]))
    return {"best": ranked[0], "median": ranked[(len(ranked) - 1) // 2], "worst": ranked[-1]}


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "-", text).strip("-").lower() or "x"


def write_viewers(cells, out: Path) -> tuple[list[list[str]], float, list[str]]:
    """Write viewers/*.html under `out`; the table rows (cells as Markdown links), the
    seconds the replays took, and the trials whose replay differs from the stored one."""
    folder = out / "viewers"
    folder.mkdir(parents=True, exist_ok=True)
    tic = time.perf_counter()
    table, differ, done = [], [], {}
    for cell in cells:
        row = [cell.scenario, cell.allocator]
        for which, trial_row in picks(cell.rows).items():
            key = (cell.scenario, cell.allocator, trial_row["trial"])
            text = f"trial {trial_row['trial']}: {trial_row['total_reward']:.1f}"
            if key not in done:
                trial, same = replay_row(trial_row)
                name = f"{_slug(cell.scenario)}--{_slug(cell.allocator)}--{which}.html"
                write_html([trial], folder / name)
                done[key] = name
                if not same:
                    differ.append(f"{cell.allocator} in {cell.scenario}, trial {key[2]}")
            row.append(f"[{text}](viewers/{done[key]})")
        table.append(row)
    return table, time.perf_counter() - tic, differ
