"""First in, first out to the closest free agent: the baseline of warehouse benchmarks.

Blind to fatigue and drift, it hands out work as a dispatcher would: the boxes in the
order they leave the belt, each to the free agent nearest it; the drop-off to one agent
at a time; everyone else waits (rests, which under in-place rests keeps them where they
are). Written in plain Python on the friendly state: it is a baseline for trials, not a
rollout policy.
"""

from __future__ import annotations

from ...conveyor import ConveyorModel, ConveyorState
from ...conveyor.team_state import TeamState
from ..base import Allocator

FIFO_TARGETS = ("next_step_cell", "current_cell")


class FifoAllocator(Allocator):
    """The box that leaves soonest to the closest free agent (docs/teams.md).

    Each step: an agent at the drop-off holding a box puts it down; an empty-handed
    agent at a box's cell picks it up; the agents holding a box elsewhere go to the
    drop-off one at a time, the closest first (the others wait, as the drop-off holds
    one agent). Then each box, lowest cell first, goes to the free agent closest to it
    (ties: humans, then robots, in order): its cell next step under 'next_step_cell',
    its cell now under 'current_cell'. Distances are on the drawing grid of
    docs/scenario.md. A human at `rest_threshold` or more rests (none: never).
    """

    name = "fifo"
    teams = True
    PRESETS = {"boxpusher": {}}  # no authors' version: it dispatches under any rules
    OPTION_HELP = {
        "target": "where a box is sought: its 'next_step_cell' or its 'current_cell'",
        "rest_threshold": "a human rests at this tiredness or more (none: never)",
    }

    def __init__(
        self,
        model: ConveyorModel,
        seed: int | None = None,
        *,
        target: str = "next_step_cell",
        rest_threshold: float | None = None,
    ) -> None:
        if target not in FIFO_TARGETS:
            raise ValueError(
                f"target: got {target!r}; allowed: {', '.join(repr(t) for t in FIFO_TARGETS)}"
            )
        if rest_threshold is not None and (
            isinstance(rest_threshold, bool) or not isinstance(rest_threshold, (int, float))
        ):
            raise ValueError(
                f"rest_threshold: got {rest_threshold!r}; allowed: a number, or none (never)"
            )
        self.target = target
        self.rest_threshold = rest_threshold
        super().__init__(model, seed)

    def act(self, state: ConveyorState | TeamState) -> tuple[int, ...]:
        team = TeamState.from_pair(state) if isinstance(state, ConveyorState) else state
        n = self.model.n
        pickup, goto_drop, putdown, rest = n, n + 1, n + 2, n + 3
        agents = [("human", i, h) for i, h in enumerate(team.humans)]
        agents += [("robot", j, r) for j, r in enumerate(team.robots)]
        where = [self._point(kind, i, a.pos) for kind, i, a in agents]
        chosen: list[int | None] = [None] * len(agents)
        boxes = {c for c in range(n) if team.belt[c]}

        for a, (kind, _, agent) in enumerate(agents):
            tired = kind == "human" and self.rest_threshold is not None
            if tired and agent.tiredness >= self.rest_threshold:
                chosen[a] = rest
            elif agent.pos == "drop" and agent.has_box:
                chosen[a] = putdown
            elif not agent.has_box and isinstance(agent.pos, int) and agent.pos in boxes:
                chosen[a] = pickup
                boxes.discard(agent.pos)
        free = [a for a, (_, _, x) in enumerate(agents) if chosen[a] is None and not x.has_box]
        next_step = self.target == "next_step_cell"
        cells = sorted(c - 1 if next_step else c for c in boxes if c > 0 or not next_step)
        for cell in cells:
            if not free:
                break
            a = min(free, key=lambda a: (_distance(where[a], (cell, 1)), a))
            chosen[a] = cell
            free.remove(a)
        for a in free:
            chosen[a] = rest

        # The drop-off holds one agent: one that stays there this step, else the closest
        # carrier; the other carriers wait.
        rest_stays = self.model.config.rest_location == "in_place"
        drop_taken = any(
            agent.pos == "drop" and (chosen[a] == putdown or (chosen[a] == rest and rest_stays))
            for a, (_, _, agent) in enumerate(agents)
        )
        drop = (n // 2, 3)
        carriers = [a for a in range(len(agents)) if chosen[a] is None]
        for a in sorted(carriers, key=lambda a: (_distance(where[a], drop), a)):
            chosen[a] = rest if drop_taken else goto_drop
            drop_taken = True
        humans, robots = chosen[: len(team.humans)], chosen[len(team.humans) :]
        return tuple(robots + humans)

    def _point(self, kind: str, i: int, pos) -> tuple[int, int]:
        """An agent's location on the drawing grid (docs/scenario.md)."""
        n = self.model.n
        if isinstance(pos, int):
            return (pos, 1)
        if pos == "drop":
            return (n // 2, 3)
        if pos == "rest":
            return (max(0, n - 2), 3)
        return (0, 3 + i) if kind == "human" else (n - 1, 3 + i)


def _distance(a: tuple[int, int], b: tuple[int, int]) -> int:
    return abs(a[0] - b[0]) + abs(a[1] - b[1])
