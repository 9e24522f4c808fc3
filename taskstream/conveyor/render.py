"""The ASCII picture of a state, on docs/scenario.md's grid (as in the paper's Fig. 2).

Row 0 is the belt (cell j at column j), row 1 the pickup locations, row 3 the
human's home (column 0), the drop-off (column n // 2) and the robot's home
(column n - 1); the authors' shared rest location, where the rules have one, is
z at column n - 2 of row 3. Boxes are X, the human H, the robot R; a * marks a
carried box.
"""

from __future__ import annotations

from .state import ConveyorState

LEGEND = "X box   H human   R robot   * carrying   D drop-off   h/r homes of H/R   z rest"


def grid_position(location: int | str, n: int) -> tuple[int, int]:
    """(column, row) of a location on the drawing grid."""
    if isinstance(location, int):
        return location, 1
    places = {"human_home": (0, 3), "drop": (n // 2, 3), "robot_home": (n - 1, 3)}
    places["rest"] = (max(0, n - 2), 3)
    return places[location]


def render(state: ConveyorState, show_rest: bool = False) -> str:
    """The picture; `show_rest` draws the shared rest location even when it is empty."""
    n = state.n
    cells: dict[tuple[int, int], str] = {}
    for j, box in enumerate(state.belt):
        cells[(j, 0)] = "X" if box else "."
        cells[(j, 1)] = "_"
    marks = [("human_home", "h"), ("drop", "D"), ("robot_home", "r")]
    if show_rest or "rest" in (state.human.pos, state.robot.pos):
        marks.append(("rest", "z"))
    for location, mark in marks:
        key = grid_position(location, n)
        cells[key] = cells.get(key, "") + mark
    for agent, letter in ((state.human, "H"), (state.robot, "R")):
        key = grid_position(agent.pos, n)
        token = letter + ("*" if agent.has_box else "")
        base = cells.get(key, "")
        cells[key] = token if base == "_" else base + token
    width = max(len(text) for text in cells.values()) + 2
    labels = {0: "belt", 1: "pickup", 2: "", 3: "floor"}
    lines = [
        f"t={state.time_step}  packed={state.packed}  missed={state.missed}  "
        f"tiredness={state.human.tiredness:.2f}  since rest={state.human.time_since_rest}"
    ]
    for row in range(4):
        line = "".join(cells.get((col, row), "").center(width) for col in range(n))
        lines.append(f"{labels[row]:<7}{line}".rstrip())
    return "\n".join(lines)
