"""An RGB frame of a state on docs/scenario.md's drawing grid, drawn with NumPy alone.

The grid has n columns and 4 rows of `CELL` pixels: row 0 the belt (a box is a
brown square on a dark cell), row 1 the pickup locations, row 2 a bar showing the
human's tiredness (full width = max_tiredness), row 3 the floor with the drop-off
(green) at column n // 2, the homes (tinted halves) at columns 0 and n - 1, and,
under the authors' rules, the shared rest location (violet) at column n - 2.
The human is drawn in the left half of its square (blue), the robot in the right
half (red), so the two never hide each other even where grid squares coincide
(small n); a carried box is a brown square inside the agent.
"""

from __future__ import annotations

import numpy as np

from ..conveyor import ConveyorState
from ..conveyor.render import grid_position

CELL = 32
ROWS = 4

BACKGROUND = (245, 245, 245)
BELT = (90, 90, 90)
BOX = (165, 110, 55)
PICKUP = (215, 215, 215)
DROP = (130, 195, 130)
HUMAN = (40, 90, 200)
HUMAN_HOME = (185, 205, 240)
ROBOT = (200, 50, 40)
ROBOT_HOME = (240, 190, 180)
REST = (205, 185, 235)
TIRED_BACK = (225, 225, 225)
TIRED = (235, 145, 40)


def _fill(frame, col, row, color, x0=0, x1=CELL, y0=0, y1=CELL):
    """Paint pixels [y0, y1) x [x0, x1) of grid square (col, row)."""
    top, left = row * CELL, col * CELL
    frame[top + y0 : top + y1, left + x0 : left + x1] = color


def draw_frame(state: ConveyorState, max_tiredness: float, show_rest: bool = False) -> np.ndarray:
    """The frame of `state`: uint8 array [4 * CELL, n * CELL, 3]; `show_rest` draws the
    shared rest location."""
    n = state.n
    frame = np.empty((ROWS * CELL, n * CELL, 3), dtype=np.uint8)
    frame[:] = BACKGROUND
    gap, box_in = 2, 8
    for j, box in enumerate(state.belt):
        _fill(frame, j, 0, BELT, gap, CELL - gap, gap, CELL - gap)
        if box:
            _fill(frame, j, 0, BOX, box_in, CELL - box_in, box_in, CELL - box_in)
        _fill(frame, j, 1, PICKUP, gap, CELL - gap, gap, CELL - gap)

    drop_col, drop_row = grid_position("drop", n)
    _fill(frame, drop_col, drop_row, DROP, gap, CELL - gap, gap, CELL - gap)
    half = CELL // 2
    for location, color, x0, x1 in (
        ("human_home", HUMAN_HOME, gap, half),
        ("robot_home", ROBOT_HOME, half, CELL - gap),
    ):
        col, row = grid_position(location, n)
        _fill(frame, col, row, color, x0, x1, CELL - 3 * gap, CELL - gap)
    if show_rest or "rest" in (state.human.pos, state.robot.pos):
        col, row = grid_position("rest", n)
        _fill(frame, col, row, REST, gap, CELL - gap, gap, 3 * gap)

    bar_top = 2 * CELL + CELL // 3
    bar_bottom = 2 * CELL + 2 * CELL // 3
    frame[bar_top:bar_bottom, gap : n * CELL - gap] = TIRED_BACK
    if max_tiredness > 0:
        width = round((n * CELL - 2 * gap) * min(1.0, state.human.tiredness / max_tiredness))
        frame[bar_top:bar_bottom, gap : gap + width] = TIRED

    for agent, color, x0 in ((state.human, HUMAN, 0), (state.robot, ROBOT, half)):
        col, row = grid_position(agent.pos, n)
        _fill(frame, col, row, color, x0 + 4, x0 + half - 4, 6, CELL - 8)
        if agent.has_box:
            _fill(frame, col, row, BOX, x0 + 6, x0 + half - 6, 10, 18)
    return frame
