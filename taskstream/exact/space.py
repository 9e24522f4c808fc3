"""The finite state space of dynamic programming: which states exist, and their indices.

With the reward rewritten per delivery (docs/scenario.md: the total is
-step_cost * H + delivery_reward * sum_k d_k (1/k + ... + 1/H)), `packed` and `missed`
need not be part of the state, and the time step is the stage. What remains takes
finitely many values: positions, boxes held, the belt's bits, and the human's
(time_since_rest, tiredness) pair, of which a horizon reaches only a few dozen.
Those pairs are found by running the kernel's own human outcomes (never a copy of the
fatigue rule) and numbered as *tiredness codes*.

A state's index packs, most significant first: human position (n + 2 values, or n + 4
when the rules use the shared rest location n + 3), human has_box, tiredness code,
robot position (n + 3 values: the location indices 0..n+2, or n + 4), robot has_box,
the n belt bits. Indices of reachable states are a sparse subset of
0 .. size - 1; arrays indexed by them are dense and allocation-free to look up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from ..conveyor import ConveyorConfig, kernel
from ..conveyor.layout import (
    BELT,
    HUMAN_HAS_BOX,
    HUMAN_POS,
    HUMAN_TIME_SINCE_REST,
    HUMAN_TIREDNESS,
    MISSED,
    PACKED,
    ROBOT_HAS_BOX,
    ROBOT_POS,
    STATE_SIZE,
    TIME_STEP,
)
from ..conveyor.state import ConveyorState, encode
from ..conveyor.team import require_pair

#: `state_index` of a state outside the space (a tiredness the table does not hold).
NOT_IN_SPACE = -1


@dataclass(frozen=True, eq=False)
class StateSpace:
    """The tiredness codes of one configuration and horizon, and the index layout."""

    n: int
    horizon: int
    human_locations: int
    """Location indices the human can take: 0 .. human_locations - 1."""
    robot_locations: int
    """Likewise for the robot."""
    code_start: np.ndarray
    """[horizon + 2] int64: the codes with time_since_rest = k are code_start[k] .. [k+1] - 1."""
    code_bits: np.ndarray
    """[n_codes] int64: each code's tiredness as float64 bits (ascending within a block)."""
    code_tsr: np.ndarray
    """[n_codes] int64: each code's time_since_rest."""

    @property
    def n_codes(self) -> int:
        return len(self.code_bits)

    @property
    def size(self) -> int:
        """Length of a dense array over all indices (reachable or not)."""
        return table_size(self.n, self.n_codes, self.human_locations, self.robot_locations)

    def index(self, state: ConveyorState) -> int:
        row = encode(state, self.n)
        return int(state_index(row, self.n, self.robot_locations, self.code_start, self.code_bits))


def location_counts(config: ConveyorConfig) -> tuple[int, int]:
    """(human, robot) location counts: the shared rest location (n + 3) widens both."""
    n = config.n
    return (n + 4 if config.human_uses_rest else n + 2), (
        n + 4 if config.robot_uses_rest else n + 3
    )


def table_size(n: int, n_codes: int, human_locations: int, robot_locations: int) -> int:
    return human_locations * 2 * n_codes * robot_locations * 2 * (1 << n)


def check_finite_human(config: ConveyorConfig) -> None:
    """Refuse a human model whose state dynamic programming cannot enumerate."""
    if not config.human.FINITE:
        raise ValueError(
            f"human: got {config.human.describe()}; allowed: for the exact solve, a human "
            "model with finitely many states (paper, linear): its muscle fractions depend "
            "on the whole history of rests"
        )


def check_no_regime(config: ConveyorConfig) -> None:
    """Refuse the bursty planner model: its regime is not in the solver's index yet."""
    if config.has_regime:
        raise ValueError(
            f"planner_arrivals: got {config.planner_arrivals.describe()}; allowed: for the "
            "exact solve, bernoulli or a schedule (the bursty model's regime is not in the "
            "solver's state)"
        )


def build_space(config: ConveyorConfig) -> StateSpace:
    """Number the (time_since_rest, tiredness) pairs the human can reach within the horizon.

    Breadth first over stages from the initial state, through every human action and
    every outcome the kernel gives it (the robot resting at home, the belt empty: the
    human's fatigue depends on neither). A human model whose state is not finite (the
    three-compartment muscle fractions) is refused in one line.
    """
    require_pair(config, "the exact solver")  # its state index is a pair's yet
    check_finite_human(config)
    check_no_regime(config)
    n, p = config.n, config.params()
    rest = n + 3
    s = encode(ConveyorState.initial(n, config.start), n)
    out = np.empty(STATE_SIZE, dtype=np.int64)
    failed = np.empty(n + 1, dtype=np.int64)
    dest = np.empty(n + 1, dtype=np.int64)
    prob = np.empty(n + 1, dtype=np.float64)
    seen = {(0, int(s[HUMAN_TIREDNESS]))}
    frontier = set(seen)
    for _ in range(config.horizon):
        reached = set()
        for tsr, bits in frontier:
            s[HUMAN_TIME_SINCE_REST] = tsr
            s[HUMAN_TIREDNESS] = bits
            for human_action in range(n + 4):
                count = kernel.human_outcomes(s, human_action, p, failed, dest, prob)
                for k in range(count):
                    kernel.apply_outcome_called(
                        s, out, rest, human_action, failed[k] == 1, dest[k], 0, 0, p
                    )
                    reached.add((int(out[HUMAN_TIME_SINCE_REST]), int(out[HUMAN_TIREDNESS])))
        frontier = reached - seen
        seen |= reached
    codes = sorted(seen)
    max_tsr = codes[-1][0]
    code_tsr = np.array([c[0] for c in codes], dtype=np.int64)
    code_bits = np.array([c[1] for c in codes], dtype=np.int64)
    code_start = np.searchsorted(code_tsr, np.arange(max_tsr + 2)).astype(np.int64)
    return StateSpace(n, config.horizon, *location_counts(config), code_start, code_bits, code_tsr)


@njit(cache=True)
def state_index(s, n, robot_locations, code_start, code_bits):
    """The index of kernel row `s` (packed, missed and time_step ignored), or NOT_IN_SPACE."""
    tsr = s[HUMAN_TIME_SINCE_REST]
    if tsr < 0 or tsr + 1 >= code_start.shape[0]:
        return NOT_IN_SPACE
    code = -1
    bits = s[HUMAN_TIREDNESS]
    for k in range(code_start[tsr], code_start[tsr + 1]):
        if code_bits[k] == bits:
            code = k
            break
    if code < 0:
        return NOT_IN_SPACE
    idx = s[HUMAN_POS] * 2 + s[HUMAN_HAS_BOX]
    idx = idx * code_bits.shape[0] + code
    idx = (idx * robot_locations + s[ROBOT_POS]) * 2 + s[ROBOT_HAS_BOX]
    return (idx << n) | s[BELT]


@njit(cache=True)
def decode_index(idx, n, robot_locations, code_tsr, code_bits, time_step, out):
    """Write into `out` the kernel row of index `idx` at `time_step` (packed, missed 0)."""
    n_codes = code_bits.shape[0]
    out[BELT] = idx & ((np.int64(1) << n) - 1)
    rest = idx >> n
    out[ROBOT_HAS_BOX] = rest % 2
    rest //= 2
    out[ROBOT_POS] = rest % robot_locations
    rest //= robot_locations
    code = rest % n_codes
    rest //= n_codes
    out[HUMAN_HAS_BOX] = rest % 2
    out[HUMAN_POS] = rest // 2
    out[HUMAN_TIREDNESS] = code_bits[code]
    out[HUMAN_TIME_SINCE_REST] = code_tsr[code]
    out[PACKED] = 0
    out[MISSED] = 0
    out[TIME_STEP] = time_step


def tabled_position(stages, t: int, key: int, horizon: int) -> int:
    """Where state `key` sits in stage t's sorted keys, for a policy's lookup; a one-line
    error for a time step outside the policy or a state it has no entry for."""
    if not 0 <= t < horizon:
        raise ValueError(
            f"state.time_step: got {t}; allowed: 0 .. {horizon - 1} (the policy covers "
            f"the configuration's horizon of {horizon} steps)"
        )
    block = stages[t]
    pos = int(np.searchsorted(block, key))
    if key < 0 or pos >= len(block) or block[pos] != key:
        raise ValueError(
            "state: not reachable from the initial state at its time step; the optimal "
            "policy is tabled for reachable states only"
        )
    return pos
