"""The paper's rule-based allocators (SPEC.md, "Allocators of the paper"), compiled.

Each returns a joint action (robot, human) for a kernel state row. The one random
choice both rules can make, "a uniformly random belt cell" for the robot, is
returned as `RANDOM_CELL` rather than drawn here, so that exact evaluation can
enumerate it; `resolve_random_cell` draws it for a sampled run. MCTS rollouts,
the Python allocators and dynamic programming all call these same functions.
"""

import numpy as np
from numba import njit

from ..conveyor.config import P_LR_BIAS, P_N
from ..conveyor.kernel import can_pickup, can_putdown
from ..conveyor.layout import (
    BELT,
    HUMAN_HAS_BOX,
    HUMAN_POS,
    ROBOT_HAS_BOX,
    ROBOT_POS,
    get_tiredness,
)

#: Robot "action": go to a uniformly random belt cell.
RANDOM_CELL = -1
#: Human target meaning "not sent to a belt cell this step".
NO_TARGET = -1


@njit(cache=True, inline="always")
def _chores(pos, has_box, belt, n):
    """pickup / putdown / goto_drop by SPEC.md's shared rules, or -1 if none applies."""
    if can_pickup(pos, has_box, belt, n):
        return n  # pickup
    if can_putdown(pos, has_box, n):
        return n + 2  # putdown
    if has_box == 1:
        return n + 1  # goto_drop
    return -1


@njit(cache=True, inline="always")
def heuristic_choice(s, p, rest_threshold):
    """Algorithm 1: the human rests when tired, else works the next-step cell nearest its
    lr_bias; the robot takes the lowest next-step cell the human is not sent to."""
    n = np.int64(p[P_N])
    bias = np.int64(p[P_LR_BIAS])
    belt = s[BELT]
    if get_tiredness(s) >= rest_threshold:
        human = n + 3
    else:
        human = _chores(s[HUMAN_POS], s[HUMAN_HAS_BOX], belt, n)
        if human < 0:
            human = n - 1
            best = n + 1  # distance to bias, larger than any real one
            for cell in range(1, n):  # a box at cell j >= 1 is next at j - 1
                if (belt >> cell) & 1 == 1:
                    d = abs(cell - 1 - bias)
                    if d < best:  # strict: ties keep the lower cell
                        best = d
                        human = cell - 1
    target = human if human < n else NO_TARGET
    robot = _chores(s[ROBOT_POS], s[ROBOT_HAS_BOX], belt, n)
    if robot < 0:
        robot = RANDOM_CELL
        for cell in range(1, n):
            if (belt >> cell) & 1 == 1 and cell - 1 != target:
                robot = cell - 1
                break
    return robot, human


@njit(cache=True, inline="always")
def greedy_choice(s, p):
    """The paper's greedy: chase the box that leaves soonest, at its current cell; blind to
    the human's tiredness and bias and to the belt's motion; the human never rests."""
    n = np.int64(p[P_N])
    belt = s[BELT]
    human = _chores(s[HUMAN_POS], s[HUMAN_HAS_BOX], belt, n)
    if human < 0:
        human = n - 1
        for cell in range(n):
            if (belt >> cell) & 1 == 1:
                human = cell
                break
    target = human if human < n else NO_TARGET
    robot = _chores(s[ROBOT_POS], s[ROBOT_HAS_BOX], belt, n)
    if robot < 0:
        robot = RANDOM_CELL
        for cell in range(n):
            if (belt >> cell) & 1 == 1 and cell != target:
                robot = cell
                break
    return robot, human


@njit(cache=True, inline="always")
def resolve_random_cell(robot, n, rng):
    if robot == RANDOM_CELL:
        return rng.integers(0, n)
    return robot
