"""The paper's published figures (SPEC.md, "The paper's figures"), to stand beside ours.

An allocator entry of an experiment file names its paper row with `paper = KEY`;
the report then puts our figures for that allocator beside the paper's.
"""

from __future__ import annotations

from dataclasses import dataclass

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
