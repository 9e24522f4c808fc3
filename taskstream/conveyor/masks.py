"""Which actions would do what they are named for, agent by agent.

Every action is always allowed (SPEC.md, "Actions"); a mask only says which ones
are not certain no-ops or pointless moves, so that a learner or a sampler need not
waste steps on them. For either agent in a state:

- `goto_i`: unless the agent is already at cell i (there it could only drift:
  the human towards lr_bias, the robot to a neighbour);
- `pickup`: iff its precondition holds (at a cell with a box, holding nothing);
- `goto_drop`: unless the agent is already at the drop-off;
- `putdown`: iff its precondition holds (at the drop-off holding a box);
- `rest`: always. For the human it recovers tiredness; for the robot it is the
  one way to stay where it is, which waiting for a box needs.

So a mask is never empty. The preconditions are the kernel's own predicates.
"""

import numpy as np
from numba import njit

from .config import P_N
from .kernel import can_pickup, can_putdown
from .layout import BELT, HUMAN_HAS_BOX, HUMAN_POS, ROBOT_HAS_BOX, ROBOT_POS, STATE_SIZE

#: Agent codes for `action_mask`.
ROBOT = 0
HUMAN = 1


@njit(cache=True)
def action_mask(s, agent, p, out):
    """Write into `out` [n + 4] (int8) 1 for each useful action of `agent` in row `s`."""
    n = np.int64(p[P_N])
    if agent == ROBOT:
        pos = s[ROBOT_POS]
        has_box = s[ROBOT_HAS_BOX]
    else:
        pos = s[HUMAN_POS]
        has_box = s[HUMAN_HAS_BOX]
    for cell in range(n):
        out[cell] = 0 if pos == cell else 1
    out[n] = 1 if can_pickup(pos, has_box, s[BELT], n) else 0
    out[n + 1] = 0 if pos == n else 1
    out[n + 2] = 1 if can_putdown(pos, has_box, n) else 0
    out[n + 3] = 1
    return out


def action_masks(s: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Both agents' masks for row `s`: int8 array [2, n + 4], row ROBOT then row HUMAN."""
    if s.shape != (STATE_SIZE,) or s.dtype != np.int64:
        raise ValueError(f"state row: got {s.dtype}{s.shape}; allowed: int64 ({STATE_SIZE},)")
    n = int(p[P_N])
    out = np.empty((2, n + 4), dtype=np.int8)
    action_mask(s, ROBOT, p, out[ROBOT])
    action_mask(s, HUMAN, p, out[HUMAN])
    return out
