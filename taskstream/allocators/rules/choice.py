"""The paper's rule-based allocators (docs/scenario.md, "The paper's allocators"), compiled.

One rule, `rule_choice`, serves the greedy policy, Algorithm 1 and the authors'
versions of both (docs/scenario.md); a small float64 vector (`RuleSettings.vector()`)
says which variant. Each returns a joint action (robot, human) for a kernel state
row. The one random choice a rule can make, "a uniformly random belt cell" for the
robot, is returned as `RANDOM_CELL` rather than drawn here, so that exact
evaluation can enumerate it; `resolve_random_cell` draws it for a sampled run.
MCTS rollouts, the Python allocators and dynamic programming all call this function.
"""

from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import asdict, dataclass, replace

import numpy as np
from numba import njit

from ...conveyor.constants import step_constants
from ...conveyor.kernel import AGENT_BITS, agent_value, can_pickup, can_putdown, draw_below
from ...conveyor.layout import (
    AT_HAS_BOX,
    AT_POS,
    AT_TIREDNESS,
    belt_column,
    get_real,
    human_column,
    robot_column,
)

#: Robot "action": go to a uniformly random belt cell (PACKED_RANDOM_CELL in a team's
#: packed actions, which hold no negative entry).
RANDOM_CELL = -1
PACKED_RANDOM_CELL = (1 << AGENT_BITS) - 1
#: Human target meaning "not sent to a belt cell this step".
NO_TARGET = -1

TARGETS = ("current_cell", "next_step_cell")
FALLBACKS = ("random_cell", "lowest_free_cell")
ROBOT_TARGETS = ("lowest", "far_from_bias")

# Slots of a rule vector.
R_TARGET = 0  # index in TARGETS
R_ENTRY_BOX = 1  # 1: a box is assumed just beyond the entry (cell n-1 always a candidate)
R_ROBOT_SEEKS_BOX = 2  # 1: the robot looks for a box cell before falling back
R_ROBOT_FALLBACK = 3  # index in FALLBACKS
R_REST_THRESHOLD = 4  # the human rests at this tiredness or more (inf: never)
R_REST_WHEN_IDLE = 5  # 1: a tired human with nothing to do rests instead of waiting at n-1
R_LAST_REST = 6  # the human rests only before this time step (inf: always)
R_ROBOT_TARGET = 7  # index in ROBOT_TARGETS
R_ROBOT_YIELDS = 8  # 1: the robot keeps off the drop-off while the human ends its step there
RULE_SIZE = 9

#: A rule vector read into scalars (`read_rule`), for a loop that applies one rule at
#: every step (the tree search's rollouts): the codes as int64, the thresholds as floats.
Rule = namedtuple(
    "Rule",
    (
        "target",
        "entry_box",
        "robot_seeks_box",
        "robot_fallback",
        "rest_threshold",
        "rest_when_idle",
        "last_rest",
        "robot_target",
        "robot_yields",
    ),
)


@dataclass(frozen=True)
class RuleSettings:
    """Which variant of the rule-based allocator: docs/scenario.md's greedy by default."""

    target: str = "current_cell"
    """Where an idle agent is sent: the 'current_cell' of a box (the lowest occupied cell:
    docs/scenario.md's greedy), or its 'next_step_cell' (where a box will be next step, the
    human's nearest its lr_bias: Algorithm 1)."""
    entry_box: bool = False
    """The authors' code assumes a box just beyond the entry, so cell n-1 is always a
    candidate target."""
    robot_seeks_box: bool = True
    """The robot looks for a box cell the human is not sent to; the authors' code
    overwrites that search, so its robot always takes its fallback."""
    robot_fallback: str = "random_cell"
    """Where the robot goes with no box cell: a 'random_cell' (docs/scenario.md), or the
    'lowest_free_cell' the human is not sent to (the authors' goto_0, or goto_1)."""
    rest_threshold: float | None = None
    """The human rests at this tiredness or more; None: never (greedy)."""
    rest_when_idle: bool = False
    """A human with no chore and no box to go for rests (if at all tired) rather than wait
    at cell n-1: the idle step is free recovery."""
    last_rest: int | None = None
    """The human rests only before this time step (a rest late in the trial cannot pay
    back); None: any time."""
    robot_target: str = "lowest"
    """Which free box cell the robot takes: the 'lowest' (leaves soonest), or the one
    'far_from_bias' (the human, drifting towards lr_bias, is surest of the near ones)."""
    robot_yields: bool = False
    """The robot does not head for (or stay at) the drop-off when the human's action ends
    its step there, which would be a collision; it rests instead."""

    def __post_init__(self) -> None:
        if self.target not in TARGETS:
            raise ValueError(
                f"target: got {self.target!r}; allowed: {', '.join(repr(t) for t in TARGETS)}"
            )
        for name in ("entry_box", "robot_seeks_box"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise ValueError(f"{name}: got {getattr(self, name)!r}; allowed: true or false")
        if self.robot_fallback not in FALLBACKS:
            raise ValueError(
                f"robot_fallback: got {self.robot_fallback!r}; allowed: "
                f"{', '.join(repr(f) for f in FALLBACKS)}"
            )
        for name in ("rest_when_idle", "robot_yields"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise ValueError(f"{name}: got {getattr(self, name)!r}; allowed: true or false")
        if self.robot_target not in ROBOT_TARGETS:
            raise ValueError(
                f"robot_target: got {self.robot_target!r}; allowed: "
                f"{', '.join(repr(t) for t in ROBOT_TARGETS)}"
            )
        last = self.last_rest
        if last is not None and not (
            isinstance(last, (int, np.integer)) and not isinstance(last, bool) and last >= 0
        ):
            raise ValueError(f"last_rest: got {last!r}; allowed: a time step >= 0, or none")
        t = self.rest_threshold
        if t is not None and (
            not isinstance(t, (int, float, np.integer, np.floating))
            or isinstance(t, bool)
            or math.isnan(t)
        ):
            raise ValueError(f"rest_threshold: got {t!r}; allowed: a number, or none (never)")

    def vector(self) -> np.ndarray:
        """The float64 vector [RULE_SIZE] that `rule_choice` reads."""
        v = np.empty(RULE_SIZE, dtype=np.float64)
        v[R_TARGET] = TARGETS.index(self.target)
        v[R_ENTRY_BOX] = float(self.entry_box)
        v[R_ROBOT_SEEKS_BOX] = float(self.robot_seeks_box)
        v[R_ROBOT_FALLBACK] = FALLBACKS.index(self.robot_fallback)
        v[R_REST_THRESHOLD] = math.inf if self.rest_threshold is None else self.rest_threshold
        v[R_REST_WHEN_IDLE] = float(self.rest_when_idle)
        v[R_LAST_REST] = math.inf if self.last_rest is None else self.last_rest
        v[R_ROBOT_TARGET] = ROBOT_TARGETS.index(self.robot_target)
        v[R_ROBOT_YIELDS] = float(self.robot_yields)
        return v


#: docs/scenario.md's greedy policy and Algorithm 1.
SPEC_GREEDY = RuleSettings()
SPEC_HEURISTIC = RuleSettings(target="next_step_cell", rest_threshold=3.0)
#: The same two as the paper's code runs them (docs/scenario.md): its greedy is its
#: heuristic without rests.
BOXPUSHER_HEURISTIC = RuleSettings(
    target="next_step_cell",
    entry_box=True,
    robot_seeks_box=False,
    robot_fallback="lowest_free_cell",
    rest_threshold=3.0,
)
BOXPUSHER_GREEDY = replace(BOXPUSHER_HEURISTIC, rest_threshold=None)
#: Both rules by preset name.
RULE_PRESETS = {
    "spec": {"greedy": SPEC_GREEDY, "heuristic": SPEC_HEURISTIC},
    "boxpusher": {"greedy": BOXPUSHER_GREEDY, "heuristic": BOXPUSHER_HEURISTIC},
}
_SPEC_GREEDY_VECTOR = SPEC_GREEDY.vector()
_SPEC_HEURISTIC_VECTOR = SPEC_HEURISTIC.vector()


def planning_rule(
    horizon: int, rest_threshold: float = 3.0, rest_when_idle: bool = True, rest_stop: int = 4
) -> RuleSettings:
    """The searches' prior, rollout and behaviour policy: Algorithm 1 resting at
    `rest_threshold`, when idle (if so set) and never in the last `rest_stop` steps (0:
    any time). The defaults are the joint search's."""
    return replace(
        SPEC_HEURISTIC,
        rest_threshold=rest_threshold,
        rest_when_idle=rest_when_idle,
        last_rest=max(0, horizon - rest_stop) if rest_stop else None,
    )


def changed_options(settings: RuleSettings, base: RuleSettings) -> dict:
    """The fields of `settings` that differ from `base`, as allocator options."""
    return {k: v for k, v in asdict(settings).items() if v != getattr(base, k)}


@njit(cache=True, inline="always")
def _chores(pos, has_box, belt, n):
    """pickup / putdown / goto_drop by docs/scenario.md's shared rules, or -1 if none applies."""
    if can_pickup(pos, has_box, belt, n):
        return n  # pickup
    if can_putdown(pos, has_box, n):
        return n + 2  # putdown
    if has_box == 1:
        return n + 1  # goto_drop
    return -1


@njit(cache=True, inline="always")
def read_rule(rule):
    """The `Rule` of the vector `rule` [RULE_SIZE]."""
    return Rule(
        np.int64(rule[R_TARGET]),
        np.int64(rule[R_ENTRY_BOX]),
        np.int64(rule[R_ROBOT_SEEKS_BOX]),
        np.int64(rule[R_ROBOT_FALLBACK]),
        rule[R_REST_THRESHOLD],
        np.int64(rule[R_REST_WHEN_IDLE]),
        rule[R_LAST_REST],
        np.int64(rule[R_ROBOT_TARGET]),
        np.int64(rule[R_ROBOT_YIELDS]),
    )


@njit(cache=True, inline="always")
def _candidates(belt, n, r):
    """Bit mask of the target cells: a box there now ('current_cell'), or next step (a box
    at cell + 1), plus cell n-1 when the rule assumes a box beyond the entry."""
    next_step = r.target != 0
    entry_box = r.entry_box == 1
    cells = belt >> 1 if next_step else belt
    if entry_box:
        cells |= np.int64(1) << (n - 1)
    return cells


@njit(cache=True, inline="always")
def rule_choice(s, p, rule):
    """The joint action (robot, human) of the rule-based allocator `rule` in row `s`.

    Human: rest when tired (before `last_rest`); else pickup, putdown, goto_drop; else
    the candidate cell (see `_candidates`) nearest lr_bias under 'next_step_cell', the
    lowest under 'current_cell' (ties: the lower cell); with none, goto_{n-1} (or rest,
    if tired and `rest_when_idle`). Robot: the same chores (keeping off the drop-off
    the human ends at, if it yields); else the lowest candidate cell the human is not
    sent to (or the one farthest from lr_bias), if it seeks boxes; else its fallback.
    """
    return rule_choice_with(s, step_constants(p), read_rule(rule))


@njit(cache=True, inline="always")
def rule_choice_with(s, k, r):
    """`rule_choice` with `p`'s constants `k` (`constants.step_constants`) and the rule
    `r` (`read_rule`) read beforehand: the team rule's choice for one human and one robot."""
    chosen = team_rule_choice(s, k, r, 1, 1)
    human = agent_value(chosen, 0)
    robot = agent_value(chosen, 1)
    return (RANDOM_CELL if robot == PACKED_RANDOM_CELL else robot), human


@njit(cache=True, inline="always")
def team_rule_choice_with(s, k, r):
    """`team_rule_choice` for the team of `k`."""
    return team_rule_choice(s, k, r, k.humans, k.robots)


@njit(cache=True)
def team_rule_action(s, p, rule):
    """`team_rule_choice` for the team of `p` and the rule vector `rule`: what the
    rule-based allocators play for a team, packed (PACKED_RANDOM_CELL to be drawn)."""
    k = step_constants(p)
    return team_rule_choice(s, k, read_rule(rule), k.humans, k.robots)


@njit(cache=True, inline="always")
def team_rule_choice(s, k, r, humans, robots):
    """The rule-based allocator's action for every agent of any team, packed in the
    kernel's order (`kernel.agent_value`: humans, then robots; PACKED_RANDOM_CELL for a
    robot sent to a uniformly random belt cell).

    Each human in turn is `rule_choice`'s human, and each robot in turn its robot,
    among the candidate cells no agent before it was sent to (so no two agents chase
    one box); a human with nothing to do waits at the highest cell not taken (the
    pair's n-1); a robot that yields keeps off the drop-off if any human ends its step
    there. For one human and one robot this is `rule_choice`, step for step; given as
    constants (`rule_choice_with`'s 1 and 1), the loops unroll at compile time.
    """
    # Every slot of s is read before the first branch: an inlined function that reads an
    # array after a branch leaves reference-count updates in the caller's loop
    # (docs/performance.md).
    n = k.n
    rest_stays = k.rest_location == 0
    g = belt_column(humans, robots)
    belt = s[g]
    may_rest = s[g + 3] < r.last_rest
    nearest_bias = r.target == 1
    rest_when_idle = r.rest_when_idle == 1
    robot_yields = r.robot_yields == 1
    seeks_box = r.robot_seeks_box == 1
    lowest_box = r.robot_target == 0
    lowest_free = r.robot_fallback == 1
    cells = _candidates(belt, n, r)
    claimed = np.int64(0)  # cells an agent before this one was sent to
    human_at_drop = False
    chosen = np.int64(0)
    for i in range(humans):
        column = human_column(humans, i)
        h_pos, h_box = s[column + AT_POS], s[column + AT_HAS_BOX]
        tired = get_real(s, column + AT_TIREDNESS)
        bias = k.biases[i]
        open_cells = cells & ~claimed
        if may_rest and tired >= r.rest_threshold:
            human = n + 3
        else:
            human = _chores(h_pos, h_box, belt, n)
            if human < 0:
                human = n - 1  # wait at the entry, or the nearest cell to it not taken
                while human > 0 and (claimed >> human) & 1 == 1:
                    human -= 1
                if nearest_bias:
                    best = n + 1  # a distance larger than any real one
                    for cell in range(n):
                        if (open_cells >> cell) & 1 == 1:
                            d = abs(cell - bias)
                            if d < best:  # strict: ties keep the lower cell
                                best = d
                                human = cell
                elif open_cells != 0:
                    human = _lowest_bit(open_cells)
                if open_cells == 0 and rest_when_idle and may_rest and tired > 0.0:
                    human = n + 3
        if human < n:
            claimed |= np.int64(1) << human
        human_at_drop = human_at_drop or _human_ends_at_drop(h_pos, human, n, rest_stays)
        chosen |= np.int64(human) << (AGENT_BITS * i)
    far_from = k.lr_bias  # the far-from-bias target reads the first human's drift
    for j in range(robots):
        column = robot_column(humans, j)
        robot = _chores(s[column + AT_POS], s[column + AT_HAS_BOX], belt, n)
        yields = robot_yields and (robot == n + 1 or robot == n + 2)
        if yields and human_at_drop:
            robot = n + 3
        if robot < 0:
            robot = PACKED_RANDOM_CELL
            if seeks_box:
                free = cells & ~claimed
                if free != 0:
                    robot = _lowest_bit(free) if lowest_box else _farthest_bit(free, far_from, n)
            if robot == PACKED_RANDOM_CELL and lowest_free:
                robot = (
                    _lowest_bit(~claimed & ((np.int64(1) << n) - 1))
                    if claimed != ((np.int64(1) << n) - 1)
                    else 0
                )
        if robot < n:
            claimed |= np.int64(1) << robot
        chosen |= np.int64(robot) << (AGENT_BITS * (humans + j))
    return chosen


@njit(cache=True, inline="always")
def _human_ends_at_drop(pos, human, n, rest_stays):
    """Whether the human's action, if it does not fail, leaves it at the drop-off
    (`rest_stays`: a rest keeps the agent where it is)."""
    if human == n + 1:
        return True
    stays = human == n or human == n + 2 or (human == n + 3 and rest_stays)
    return pos == n and stays


@njit(cache=True, inline="always")
def _farthest_bit(mask, cell, n):
    """The set bit of a non-zero mask farthest from `cell` (ties: the lower)."""
    best = -1
    best_d = -1
    for c in range(n):
        if (mask >> c) & 1 == 1 and abs(c - cell) > best_d:
            best_d = abs(c - cell)
            best = c
    return best


@njit(cache=True, inline="always")
def _lowest_bit(mask):
    """The index of the lowest set bit of a non-zero mask."""
    cell = 0
    while (mask >> cell) & 1 == 0:
        cell += 1
    return cell


@njit(cache=True, inline="always")
def heuristic_choice(s, p, rest_threshold):
    """Algorithm 1 (docs/scenario.md): `rule_choice` with next-step cells and a rest threshold."""
    rule = _SPEC_HEURISTIC_VECTOR.copy()
    rule[R_REST_THRESHOLD] = rest_threshold
    return rule_choice(s, p, rule)


@njit(cache=True, inline="always")
def greedy_choice(s, p):
    """docs/scenario.md's greedy: chase the box that leaves soonest, at its current cell; blind to
    the human's tiredness and bias and to the belt's motion; the human never rests."""
    return rule_choice(s, p, _SPEC_GREEDY_VECTOR)


@njit(cache=True, inline="always")
def resolve_random_cell(robot, n, rng):
    if robot == RANDOM_CELL:
        return draw_below(rng, n)
    return robot
