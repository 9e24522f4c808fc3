"""The paper's published figures, to stand beside ours: its tables, and the per-trial
results its authors' code printed.

An allocator entry of an experiment file names its paper row with `paper = KEY` (the
paper's tables, as in docs/scenario.md) or the authors' published trials with
`published = KEY` (at the scenario's n); the report then puts our figures for that
allocator beside them.
"""

from __future__ import annotations

import csv
import functools
import io
from dataclasses import dataclass
from importlib import resources

import numpy as np

#: Paper row keys and what they name.
PAPER_ALLOCATORS = {
    "random": "Random policy",
    "greedy": "Greedy policy",
    "mcts_random": "MCTS, random rollouts",
    "mcts_heuristic": "MCTS, heuristic rollouts",
}


@dataclass(frozen=True)
class PaperFigure:
    """A published mean and its 95% half-width (None where the paper gives none)."""

    mean: float
    half_width: float | None = None


#: (paper key, belt length n) -> metric -> the paper's figure.
PAPER_RESULTS: dict[tuple[str, int], dict[str, PaperFigure]] = {
    ("random", 5): {
        "total_reward": PaperFigure(-28.3, 1.1),
        "packed": PaperFigure(0.30, 0.20),
        "rests": PaperFigure(6.5),
    },
    ("greedy", 5): {"total_reward": PaperFigure(34.8, 2.7), "packed": PaperFigure(8.28, 0.31)},
    ("mcts_random", 5): {
        "total_reward": PaperFigure(44.8, 2.6),
        "packed": PaperFigure(9.22, 0.26),
    },
    ("mcts_heuristic", 5): {
        "total_reward": PaperFigure(52.8, 1.7),
        "packed": PaperFigure(10.26, 0.20),
        "rests": PaperFigure(3.3),
    },
    ("mcts_heuristic", 9): {
        "total_reward": PaperFigure(50.6, 1.9),
        "packed": PaperFigure(10.08, 0.18),
    },
    ("mcts_heuristic", 13): {
        "total_reward": PaperFigure(46.5, 3.0),
        "packed": PaperFigure(9.46, 0.28),
    },
}


@dataclass(frozen=True)
class PaperTable:
    """One of the paper's tables: which rows (paper key, n) and which metrics it shows."""

    title: str
    rows: tuple[tuple[str, int], ...]
    metrics: tuple[str, ...]


PAPER_TABLES = (
    PaperTable(
        "Table I: average total reward of the task allocators (n = 5)",
        (("random", 5), ("greedy", 5), ("mcts_random", 5)),
        ("total_reward", "packed"),
    ),
    PaperTable(
        "Table II: MCTS with random and with heuristic rollouts (n = 5)",
        (("mcts_random", 5), ("mcts_heuristic", 5)),
        ("total_reward", "packed"),
    ),
    PaperTable(
        "Table III: average rest count (n = 5)",
        (("random", 5), ("mcts_heuristic", 5)),
        ("rests", "human_rests", "robot_rests"),
    ),
    PaperTable(
        "Table IV: MCTS with heuristic rollouts across belt lengths",
        (("mcts_heuristic", 5), ("mcts_heuristic", 9), ("mcts_heuristic", 13)),
        ("total_reward", "packed"),
    ),
)

#: The settings of the paper's experiments; a scenario that differs is flagged in the report.
PAPER_SETTINGS = {"horizon": 30, "lr_bias": 0, "arrivals": "paper", "trials": 50}


# --- the authors' published trials ----------------------------------------------------

#: Published row keys (the `allocator` column of the published per-trial results) and
#: what they name. An experiment file's allocator says `published = KEY`; the belt
#: length is the scenario's n.
PUBLISHED_ALLOCATORS = {
    "random": "Random policy",
    "greedy": "Greedy policy",
    "mcts_random_rollouts": "MCTS, random rollouts",
    "mcts_heuristic": "MCTS, heuristic rollouts",
}

#: (published key, n) -> the authors' script whose printed trials they are.
PUBLISHED_SCRIPTS = {
    ("random", 5): "random_actions",
    ("greedy", 5): "greedy_actions",
    ("mcts_random_rollouts", 5): "mcts_random_sim",
    ("mcts_heuristic", 5): "mcts",
    ("mcts_heuristic", 9): "mcts_9",
    ("mcts_heuristic", 13): "mcts_13",
}

#: Our metric -> the column of the published per-trial results.
PUBLISHED_COLUMNS = {
    "total_reward": "total_reward",
    "packed_before_last": "packed_after_29_steps",
    "packed": "packed_after_30_steps",
    "human_rests": "human_rest_actions",
    "robot_rests": "robot_rest_actions",
    "missed_before_last": "missed_after_29_steps",
}

#: The package data file of the published per-trial results.
PUBLISHED_DATA = "data/boxpusher_trials.csv"


@dataclass(frozen=True)
class PublishedTrials:
    """The published trials of one experiment of the authors' code (50 of them)."""

    key: str
    """A key of PUBLISHED_ALLOCATORS."""
    n: int
    script: str
    """The authors' script that ran them (PUBLISHED_SCRIPTS)."""
    columns: tuple[tuple[str, tuple[float, ...]], ...]
    """Our metric name -> its value in each trial, in trial order."""

    def values(self, metric: str) -> np.ndarray:
        """One metric over the trials, shape [trials]."""
        return np.array(dict(self.columns)[metric], dtype=np.float64)

    @property
    def trials(self) -> int:
        return len(self.columns[0][1])


@functools.cache
def published_trials() -> dict[tuple[str, int], PublishedTrials]:
    """(published key, n) -> the authors' published trials, read from the package data."""
    text = resources.files(__package__).joinpath(PUBLISHED_DATA).read_text(encoding="utf-8")
    groups: dict[tuple[str, int], list[dict]] = {}
    for row in csv.DictReader(io.StringIO(text)):
        groups.setdefault((row["allocator"], int(row["n"])), []).append(row)
    result = {}
    for (key, n), rows in groups.items():
        rows.sort(key=lambda r: int(r["trial"]))
        columns = tuple(
            (metric, tuple(float(r[column]) for r in rows))
            for metric, column in PUBLISHED_COLUMNS.items()
        )
        result[key, n] = PublishedTrials(key, n, PUBLISHED_SCRIPTS[key, n], columns)
    return result


def published_lengths(key: str) -> tuple[int, ...]:
    """The belt lengths at which `key` was published."""
    return tuple(n for k, n in PUBLISHED_SCRIPTS if k == key)


def published_settings(key: str) -> tuple[str, dict]:
    """The allocator name and options (the "boxpusher" preset's, resolved) that stand for
    the authors' allocator `key`, to flag an experiment that runs something else."""
    from ..allocators import allocator_presets

    name, extra = _PUBLISHED_AS[key]
    return name, {**allocator_presets(name)["boxpusher"], **extra}


_PUBLISHED_AS = {
    "random": ("random", {}),
    "greedy": ("greedy", {}),
    "mcts_random_rollouts": ("mcts", {"rollout": "random"}),
    "mcts_heuristic": ("mcts", {"rollout": "heuristic"}),
}
