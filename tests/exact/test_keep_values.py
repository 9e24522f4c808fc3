"""`solve(keep_values=True)`: V* and Q* of reachable states, on the scale of a trial's
reward: V* of the start is the optimal value, V* = max Q*, and the greedy policy in Q*
is the tabled optimal policy's value."""

from __future__ import annotations

import numpy as np
import pytest

import taskstream as ts
from taskstream.conveyor import ConveyorConfig, ConveyorModel
from taskstream.exact.solve import solve


@pytest.fixture(scope="module")
def solved():
    config = ConveyorConfig(n=2, horizon=5)
    return ConveyorModel(config), solve(config, keep_values=True)


def test_the_start_value_is_the_optimal_value(solved):
    model, solution = solved
    start = model.initial_state()
    assert solution.state_value(start) == pytest.approx(
        solution.values["bernoulli"]["optimal"][0], abs=1e-9
    )


def test_v_star_is_the_best_q_star_and_the_policy_attains_it(solved):
    model, solution = solved
    actions = model.n_actions
    checked = 0
    for seed in range(12):
        record = ts.run_episode(
            model, ts.make_allocator("random", model, seed=seed), "bernoulli", seed=seed,
            trace=True,
        )  # fmt: skip
        for step in record.trace:
            state = step.state
            q = np.array(
                [[solution.action_value(model, state, r, h) for h in range(actions)]
                 for r in range(actions)]
            )  # fmt: skip
            v = solution.state_value(state)
            assert v == pytest.approx(q.max(), abs=1e-9)
            robot, human = solution.joint_action(state)
            assert q[robot, human] == pytest.approx(v, abs=1e-9)
            checked += 1
    assert checked == 12 * model.config.horizon


def test_at_the_horizon_nothing_is_left(solved):
    model, solution = solved
    last = ts.run_episode(
        model, ts.make_allocator("heuristic", model), "bernoulli", seed=0, trace=True
    ).trace[-1]
    assert last.next_state.time_step == model.config.horizon
    assert solution.state_value(last.next_state) == 0.0


def test_values_need_keep_values():
    config = ConveyorConfig(n=1, horizon=3)
    model = ConveyorModel(config)
    solution = solve(config)
    with pytest.raises(ValueError, match="keep_values"):
        solution.state_value(model.initial_state())
