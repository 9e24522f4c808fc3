"""Action names and indices, and location names and indices.

Each agent has n + 4 actions: goto_0 .. goto_{n-1} are 0 .. n-1, then pickup = n,
goto_drop = n + 1, putdown = n + 2, rest = n + 3. Locations: belt pickup cells
0 .. n-1, then DROP = n, HUMAN_HOME = n + 1, ROBOT_HOME = n + 2 and REST = n + 3
(the shared rest location of the authors' rules, `rest_location = "shared"`). These
index formulas are the whole encoding; the kernel uses the same ones.
"""

from __future__ import annotations

import numpy as np

ACTION_WORDS = ("pickup", "goto_drop", "putdown", "rest")
LOCATION_WORDS = ("drop", "human_home", "robot_home", "rest")


def n_actions(n: int) -> int:
    return n + 4


def action_names(n: int) -> tuple[str, ...]:
    return tuple(f"goto_{i}" for i in range(n)) + ACTION_WORDS


def action_index(action: str | int, n: int) -> int:
    """The index of an action given by name or index; ValueError lists what is valid."""
    if isinstance(action, (int, np.integer)) and not isinstance(action, bool):
        if 0 <= action < n + 4:
            return int(action)
    elif isinstance(action, str):
        if action in ACTION_WORDS:
            return n + ACTION_WORDS.index(action)
        if action.startswith("goto_") and action[5:].isdigit():
            cell = int(action[5:])
            if cell < n:
                return cell
    raise ValueError(
        f"unknown action {action!r}; allowed: goto_0 .. goto_{n - 1}, "
        f"{', '.join(ACTION_WORDS)}, or an index 0 .. {n + 3}"
    )


def action_name(index: int, n: int) -> str:
    return action_names(n)[action_index(index, n)]


def location_index(pos: str | int, n: int) -> int:
    """A position as stored in the kernel: a cell 0..n-1, or n + k for the k-th location word."""
    if isinstance(pos, (int, np.integer)) and not isinstance(pos, bool) and 0 <= pos < n:
        return int(pos)
    if isinstance(pos, str) and pos in LOCATION_WORDS:
        return n + LOCATION_WORDS.index(pos)
    raise ValueError(
        f"unknown position {pos!r}; allowed: a belt cell 0 .. {n - 1} or one of "
        f"{', '.join(repr(w) for w in LOCATION_WORDS)}"
    )


def location_name(index: int, n: int) -> str | int:
    return int(index) if index < n else LOCATION_WORDS[index - n]
