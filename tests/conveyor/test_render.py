"""The ASCII picture puts boxes X, the human H, the robot R and the drop-off D on docs/scenario.md's
grid: belt cell j at (j, 0), pickup j at (j, 1), HUMAN_HOME (0, 3), DROP (n // 2, 3),
ROBOT_HOME (n - 1, 3)."""

from __future__ import annotations

import pytest

from taskstream.conveyor import ConveyorConfig, ConveyorModel, ConveyorState, HumanState, RobotState
from taskstream.conveyor.render import grid_position, render

LABEL = 7  # every row starts with its label, padded to this width


def grid(picture: str, n: int) -> dict[tuple[int, int], str]:
    """{(column, row): text} read back from a picture (header line first)."""
    rows = picture.split("\n")[1:]
    assert len(rows) == 4
    belt = rows[0][LABEL:]
    marks = [i for i, c in enumerate(belt) if c in "X."]
    assert len(marks) == n
    width = marks[1] - marks[0] if n > 1 else len(belt) + 100
    cells = {}
    for r, line in enumerate(rows):
        body = line[LABEL:]
        for col in range(n):
            text = body[col * width : (col + 1) * width].strip()
            if text:
                cells[(col, r)] = text
        assert not body[n * width :].strip(), f"row {r} runs past column {n - 1}: {line!r}"
    return cells


def where(cells, letter: str) -> list[tuple[int, int]]:
    return [k for k, text in cells.items() if letter in text]


def test_initial_state_n5():
    cells = grid(render(ConveyorState.initial(5)), 5)
    assert where(cells, "X") == []
    assert [cells[(j, 0)] for j in range(5)] == ["."] * 5
    assert where(cells, "H") == [(0, 3)]
    assert where(cells, "R") == [(4, 3)]
    assert where(cells, "D") == [(2, 3)]
    assert "*" not in "".join(cells.values())


def test_boxes_agents_and_carrying_n5():
    s = ConveyorState(
        belt=(1, 0, 1, 0, 1),
        human=HumanState(pos=3, has_box=True, tiredness=1.25, time_since_rest=2),
        robot=RobotState(pos="drop", has_box=False),
        packed=4,
        missed=2,
        time_step=11,
    )
    picture = render(s)
    cells = grid(picture, 5)
    assert sorted(where(cells, "X")) == [(0, 0), (2, 0), (4, 0)]
    assert where(cells, "H") == [(3, 1)] and "*" in cells[(3, 1)]
    assert where(cells, "R") == [(2, 3)] and "D" in cells[(2, 3)] and "*" not in cells[(2, 3)]
    header = picture.split("\n")[0]
    for text in ("t=11", "packed=4", "missed=2", "1.25"):
        assert text in header


def test_robot_on_a_cell_carrying_n9():
    s = ConveyorState(
        belt=(0,) * 8 + (1,),
        human=HumanState(pos="drop"),
        robot=RobotState(pos=7, has_box=True),
    )
    cells = grid(render(s), 9)
    assert where(cells, "X") == [(8, 0)]
    assert where(cells, "R") == [(7, 1)] and "*" in cells[(7, 1)]
    assert where(cells, "H") == [(4, 3)] and "D" in cells[(4, 3)]


def test_one_cell_every_floor_location_coincides():
    """n = 1: HUMAN_HOME, DROP and ROBOT_HOME are all (0, 3)."""
    cells = grid(render(ConveyorState.initial(1)), 1)
    assert set(cells) == {(0, 0), (0, 1), (0, 3)}
    for letter in "HRD":
        assert where(cells, letter) == [(0, 3)]
    s = ConveyorState(
        belt=(1,), human=HumanState(pos=0, has_box=True), robot=RobotState(pos="drop")
    )
    cells = grid(render(s), 1)
    assert where(cells, "X") == [(0, 0)]
    assert where(cells, "H") == [(0, 1)] and "*" in cells[(0, 1)]
    assert where(cells, "R") == [(0, 3)]


def test_two_cells_drop_and_robot_home_coincide():
    """n = 2: DROP (1, 3) and ROBOT_HOME (1, 3) share a grid point; HUMAN_HOME is (0, 3)."""
    cells = grid(render(ConveyorState.initial(2)), 2)
    assert where(cells, "H") == [(0, 3)]
    assert where(cells, "R") == [(1, 3)] and where(cells, "D") == [(1, 3)]
    s = ConveyorState(
        belt=(0, 1), human=HumanState(pos="drop", has_box=True), robot=RobotState(pos=0)
    )
    cells = grid(render(s), 2)
    assert where(cells, "H") == [(1, 3)] and "*" in cells[(1, 3)]
    assert where(cells, "R") == [(0, 1)]
    assert where(cells, "X") == [(1, 0)]


@pytest.mark.parametrize("n", [1, 2, 3, 5, 9])
def test_grid_positions(n):
    assert grid_position(0, n) == (0, 1)
    assert grid_position(n - 1, n) == (n - 1, 1)
    assert grid_position("human_home", n) == (0, 3)
    assert grid_position("drop", n) == (n // 2, 3)
    assert grid_position("robot_home", n) == (n - 1, 3)


def test_model_render_is_render():
    model = ConveyorModel(ConveyorConfig(n=3))
    s = ConveyorState(belt=(1, 1, 0), human=HumanState(pos=1), robot=RobotState(pos=2))
    assert model.render(s) == render(s)
