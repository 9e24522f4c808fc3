"""The report's section on teams (docs/teams.md): each agent's share of the work in every
team scenario, and total reward against the team's size."""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path

import numpy as np

from ...conveyor.team import agent_names
from ..document import Block, table
from ..stats import mean_interval
from .cells import Cell, fmt

#: A stored agent's figures the section shows: (key, heading).
AGENT_FIGURES = (("delivered", "delivered"), ("rests", "rests"), ("yields", "yields"))


def team_of(cell: Cell) -> tuple[int, int]:
    """(humans, robots) of the cell's scenario."""
    return int(cell.config.get("humans", 1)), int(cell.config.get("robots", 1))


def is_team(cell: Cell) -> bool:
    return team_of(cell) != (1, 1)


def team_blocks(cells: list[Cell], out: Path) -> tuple[list[Block], list[Path]]:
    """The section "The team", if any scenario has more than one human or robot."""
    if not any(is_team(c) for c in cells):
        return [], []
    blocks = [
        Block("h2", "The team"),
        Block(
            "p",
            "Each agent's share, mean over trials ± the 95% Student-t half-width: boxes it "
            "delivered, rest actions it was given, and steps it gave way in a conflict "
            "(docs/scenario.md, 'A team'). Agents in the joint action's order: robots, then "
            "humans.",
        ),
    ]
    by_scenario: dict[str, list[Cell]] = defaultdict(list)
    for cell in cells:
        by_scenario[cell.scenario].append(cell)
    for scenario, members in by_scenario.items():
        humans, robots = team_of(members[0])
        names = agent_names(humans, robots)
        blocks.append(Block("h3", f"{scenario}: {humans} + {robots} at n = {members[0].n}"))
        header = ["allocator", "trials"]
        for key, heading in AGENT_FIGURES:
            shown = [a for a in names if key != "rests" or a.startswith("human")]
            header += [f"{a} {heading}" for a in shown]
        rows = []
        for cell in members:
            shares = _shares(cell)
            row = [cell.allocator, str(len(cell.rows))]
            for key, _ in AGENT_FIGURES:
                for a in names:
                    if key == "rests" and not a.startswith("human"):
                        continue
                    values = shares.get((a, key))
                    row.append("—" if values is None else fmt(mean_interval(values), "packed"))
            rows.append(row)
        blocks.append(table(header, rows))
    path = out / "team-size.png"
    if figure_team_size(cells, path):
        caption = (
            "Total reward against the team (humans + robots), each allocator's mean with its "
            "95% Student-t interval, one panel a belt length."
        )
        blocks += [Block("h3", caption), Block("img", path.name, header=(caption,))]
        return blocks, [path]
    return blocks, []


def _shares(cell: Cell) -> dict[tuple[str, str], np.ndarray]:
    """(agent, figure) -> its values over the cell's trials (none if a trial lacks them)."""
    per_trial = [json.loads(r["agents"]) if r.get("agents") else None for r in cell.rows]
    if not per_trial or any(t is None for t in per_trial):
        return {}
    out: dict[tuple[str, str], list[float]] = defaultdict(list)
    for agents in per_trial:
        for agent in agents:
            for key, _ in AGENT_FIGURES:
                out[agent["name"], key].append(float(agent[key]))
    return {k: np.array(v) for k, v in out.items() if len(v) == len(per_trial)}


def figure_team_size(cells: list[Cell], path: Path) -> bool:
    """Draw total reward against team size, if some belt length has two or more teams."""
    by_n: dict[int, dict[str, dict[tuple[int, int], Cell]]] = defaultdict(lambda: defaultdict(dict))
    for cell in cells:
        by_n[cell.n][cell.allocator].setdefault(team_of(cell), cell)
    panels = {
        n: series
        for n, series in sorted(by_n.items())
        if len({t for s in series.values() for t in s}) >= 2
    }
    if not panels:
        return False
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.5 * len(panels), 4.2), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(panels)))
    for ax, (n, series) in zip(axes, panels.items(), strict=True):
        teams = sorted({t for s in series.values() for t in s}, key=lambda t: (sum(t), t))
        where = {t: k for k, t in enumerate(teams)}
        spread = 0.25 / max(1, len(series) - 1)
        for k, (label, by_team) in enumerate(series.items()):
            points = sorted(by_team, key=lambda t: where[t])
            xs = [where[t] + (k - (len(series) - 1) / 2) * spread for t in points]
            intervals = [by_team[t].interval("total_reward") for t in points]
            means = [i.mean for i in intervals]
            halves = [0.0 if np.isnan(i.half_width) else i.half_width for i in intervals]
            ax.errorbar(xs, means, yerr=halves, marker="o", capsize=3, label=label)
        ax.set_xticks(range(len(teams)), [f"{h} + {r}" for h, r in teams])
        ax.set_xlabel("team: humans + robots")
        ax.set_ylabel("total reward")
        ax.set_title(f"n = {n}")
        ax.grid(alpha=0.3)
    axes[-1].legend(fontsize=8, loc="best")
    fig.savefig(path, dpi=110)
    return True
