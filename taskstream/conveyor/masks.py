"""Which actions would do what they are named for, agent by agent.

Every action is always allowed (docs/scenario.md, "Actions"); a mask only says which ones
are not certain no-ops or pointless moves, so that a learner or a sampler need not
waste steps on them. For either agent in a state:

- `goto_i`: unless the agent is already at cell i (there it could only drift:
  the human towards lr_bias, the robot to a neighbour);
- `pickup`: iff its precondition holds (at a cell with a box, holding nothing);
- `goto_drop`: unless the agent is already at the drop-off;
- `putdown`: iff its precondition holds (at the drop-off holding a box);
- `rest`: always. For the human it recovers tiredness; for the robot it is the
  one way to stay where it is, which waiting for a box needs.

Under the authors' shared rest location (`rest_location = "shared"`) a rest moves the
agent there, so a goto to where it stands is its one way to stay (waiting at the entry
cell for a box, say): there every goto is useful.

So a mask is never empty. The preconditions are the kernel's own predicates.

`is_legal` is another, narrower notion, the authors' code's (docs/scenario.md): every
goto and rest always, pickup and putdown only when their precondition holds. Their
MCTS searches and samples only legal actions.
"""

import numpy as np
from numba import njit

from .config import P_N
from .constants import step_constants
from .kernel import can_pickup, can_putdown, rest_destination
from .layout import (
    AT_HAS_BOX,
    AT_POS,
    BELT,
    HUMAN_HAS_BOX,
    HUMAN_POS,
    ROBOT_HAS_BOX,
    ROBOT_POS,
    STATE_SIZE,
    belt_column,
    human_column,
    robot_column,
)

#: Agent codes for `action_mask`.
ROBOT = 0
HUMAN = 1


@njit(cache=True, inline="always")
def agent_place(s, agent):
    """(position, has_box) of `agent` in row `s`."""
    if agent == ROBOT:
        return s[ROBOT_POS], s[ROBOT_HAS_BOX]
    return s[HUMAN_POS], s[HUMAN_HAS_BOX]


@njit(cache=True, inline="always")
def is_useful(s, agent, action, p):
    """Whether `action` of `agent` in row `s` is in its mask (the rules above)."""
    n = np.int64(p[P_N])
    pos, has_box = agent_place(s, agent)
    return useful_at(pos, has_box, s[BELT], action, n, step_constants(p))


@njit(cache=True, inline="always")
def useful_at(pos, has_box, belt, action, n, k):
    """`is_useful` for an agent at `pos` holding `has_box`, the belt's bits `belt` and
    `p`'s constants `k`: any agent of any team."""
    # A goto to where the agent stands is its one way to stay there when a rest moves it.
    stays_by_goto = rest_destination(pos, n, k) != pos
    if action < n:
        return pos != action or stays_by_goto
    if action == n:
        return can_pickup(pos, has_box, belt, n)
    if action == n + 1:
        return pos != n or stays_by_goto
    if action == n + 2:
        return can_putdown(pos, has_box, n)
    return True


@njit(cache=True)
def team_action_mask(s, p, out):
    """Write into `out` [agents, n + 4] (int8) every agent's mask, in the joint action's
    order (robots, then humans), for a team's row `s`."""
    k = step_constants(p)
    n, humans, robots = k.n, k.humans, k.robots
    belt = s[belt_column(humans, robots)]
    for a in range(robots + humans):
        column = robot_column(humans, a) if a < robots else human_column(humans, a - robots)
        pos, has_box = s[column + AT_POS], s[column + AT_HAS_BOX]
        for action in range(n + 4):
            out[a, action] = 1 if useful_at(pos, has_box, belt, action, n, k) else 0
    return out


@njit(cache=True)
def action_mask(s, agent, p, out):
    """Write into `out` [n + 4] (int8) 1 for each useful action of `agent` in row `s`."""
    for action in range(np.int64(p[P_N]) + 4):
        out[action] = 1 if is_useful(s, agent, action, p) else 0
    return out


@njit(cache=True, inline="always")
def is_legal(s, agent, action, p):
    """Whether `action` is legal for `agent` in row `s` in the authors' sense."""
    n = np.int64(p[P_N])
    pos, has_box = agent_place(s, agent)
    if action == n:
        return can_pickup(pos, has_box, s[BELT], n)
    if action == n + 2:
        return can_putdown(pos, has_box, n)
    return True


@njit(cache=True, inline="always")
def legal_count(s, agent, p):
    """How many of `agent`'s n + 4 actions are legal: n + 2, plus pickup or putdown."""
    n = np.int64(p[P_N])
    return n + 2 + np.int64(is_legal(s, agent, n, p)) + np.int64(is_legal(s, agent, n + 2, p))


@njit(cache=True, inline="always")
def nth_legal(s, agent, k, p):
    """The k-th legal action of `agent` (0-based, in index order)."""
    n = np.int64(p[P_N])
    for action in range(n + 4):
        if is_legal(s, agent, action, p):
            if k == 0:
                return action
            k -= 1
    return n + 3


def action_masks(s: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Both agents' masks for row `s`: int8 array [2, n + 4], row ROBOT then row HUMAN."""
    if s.shape != (STATE_SIZE,) or s.dtype != np.int64:
        raise ValueError(f"state row: got {s.dtype}{s.shape}; allowed: int64 ({STATE_SIZE},)")
    n = int(p[P_N])
    out = np.empty((2, n + 4), dtype=np.int8)
    action_mask(s, ROBOT, p, out[ROBOT])
    action_mask(s, HUMAN, p, out[HUMAN])
    return out
