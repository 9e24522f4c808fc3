"""The action masks: what they promise, checked against the kernel's own outcomes."""

import numpy as np
import pytest

from taskstream.conveyor import (
    ConveyorConfig,
    ConveyorModel,
    ConveyorState,
    HumanState,
    RobotState,
    kernel,
)
from taskstream.conveyor.layout import HUMAN_POS, ROBOT_POS, STATE_SIZE, TIME_STEP
from taskstream.conveyor.masks import HUMAN, ROBOT, action_masks

N = 5
PICKUP, GOTO_DROP, PUTDOWN, REST = N, N + 1, N + 2, N + 3


def masks_of(state: ConveyorState, n: int = N) -> np.ndarray:
    model = ConveyorModel(ConveyorConfig(n=n))
    return action_masks(model.encode(state), model.params)


def test_initial_state_masks_only_the_impossible_chores():
    m = masks_of(ConveyorState.initial(N))
    expected = [1] * N + [0, 1, 0, 1]  # no box to pick up, nothing to put down
    assert m.dtype == np.int8 and m.shape == (2, N + 4)
    assert m[ROBOT].tolist() == expected and m[HUMAN].tolist() == expected


def test_pickup_needs_a_box_at_the_cell_and_free_hands():
    belt = (0, 0, 1, 0, 0)
    free = masks_of(ConveyorState(belt, HumanState(pos=2), RobotState(pos=3)))
    assert free[HUMAN][PICKUP] == 1 and free[ROBOT][PICKUP] == 0
    assert free[HUMAN][2] == 0  # already at cell 2: goto_2 could only drift
    full = masks_of(ConveyorState(belt, HumanState(pos=2, has_box=True), RobotState(pos=3)))
    assert full[HUMAN][PICKUP] == 0


def test_putdown_needs_the_drop_off_and_a_box():
    at_drop = masks_of(ConveyorState((0,) * N, HumanState(pos=1), RobotState("drop", True)))
    assert at_drop[ROBOT][PUTDOWN] == 1 and at_drop[ROBOT][GOTO_DROP] == 0
    empty = masks_of(ConveyorState((0,) * N, HumanState(pos="drop"), RobotState(pos=0)))
    assert empty[HUMAN][PUTDOWN] == 0 and empty[HUMAN][GOTO_DROP] == 0


def _random_states(model: ConveyorModel, count: int, seed: int):
    """Rows visited by random joint actions (reachable states, varied)."""
    rng = np.random.default_rng(seed)
    s = model.encode(model.initial_state())
    out = np.empty_like(s)
    for _ in range(count):
        yield s.copy()
        ra, ha = rng.integers(model.n_actions, size=2)
        kernel.sample_step(s, out, ra, ha, model.params, rng, kernel.ARRIVAL_RANDOM)
        s, out = out, s
        if s[TIME_STEP] >= 60:  # restart now and then so that early states recur
            s = model.encode(model.initial_state())


@pytest.mark.parametrize("n", [1, 3, 5])
def test_masks_agree_with_the_kernels_outcomes(n):
    """pickup/putdown are allowed exactly when the kernel would carry them out (the other
    agent held still, so no collision); goto_i is masked exactly at cell i; rest never."""
    model = ConveyorModel(ConveyorConfig(n=n, lr_bias=n // 2))
    out = np.empty(STATE_SIZE, dtype=np.int64)
    for s in _random_states(model, 2000, seed=n):
        m = action_masks(s, model.params)
        for agent, pick_ev, put_ev, pos in (
            (HUMAN, kernel.EV_HUMAN_PICKUP, kernel.EV_HUMAN_PUTDOWN, s[HUMAN_POS]),
            (ROBOT, kernel.EV_ROBOT_PICKUP, kernel.EV_ROBOT_PUTDOWN, s[ROBOT_POS]),
        ):
            for action, event in ((n, pick_ev), (n + 2, put_ev)):
                if agent == HUMAN:  # the robot rests (stays put): no collision possible
                    ev = kernel.apply_outcome(s, out, n + 3, action, False, 0, 0, 0, model.params)
                else:  # the human fails (stays put)
                    ev = kernel.apply_outcome(s, out, action, n + 3, True, 0, 0, 0, model.params)
                assert bool(ev & event) == bool(m[agent][action])
            assert [m[agent][c] for c in range(n)] == [int(c != pos) for c in range(n)]
            assert m[agent][n + 1] == int(pos != n)
            assert m[agent][n + 3] == 1


def test_under_the_shared_rest_location_a_goto_where_the_agent_stands_is_useful():
    """There a rest moves the agent away, so a goto to its own cell or the drop-off is its
    one way to stay (the robot waiting at the entry cell for a box)."""
    model = ConveyorModel(ConveyorConfig.preset("boxpusher", n=N))
    state = ConveyorState((0,) * N, HumanState(pos="drop"), RobotState(pos=N - 1))
    m = action_masks(model.encode(state), model.params)
    assert m[ROBOT][N - 1] == 1 and m[HUMAN][GOTO_DROP] == 1
    stays = np.empty(STATE_SIZE, dtype=np.int64)
    kernel.apply_outcome(model.encode(state), stays, N - 1, GOTO_DROP, False, 0, N - 1, 0,
                         model.params)  # fmt: skip
    assert model.decode(stays).robot.pos == N - 1 and model.decode(stays).human.pos == "drop"
    rests = np.empty(STATE_SIZE, dtype=np.int64)
    kernel.apply_outcome(model.encode(state), rests, REST, REST, False, 0, 0, 0, model.params)
    assert model.decode(rests).robot.pos == "rest" and model.decode(rests).human.pos == "rest"
    assert masks_of(state)[ROBOT][N - 1] == 0  # the text's rules: rest stays in place
