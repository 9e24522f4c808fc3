"""Hypothesis strategies for configurations and valid states, and comparison helpers."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from hypothesis import strategies as st

from taskstream.conveyor import ConveyorConfig, ConveyorModel, ConveyorState, HumanState, RobotState
from taskstream.conveyor.state import implied_tiredness

SIZES = (1, 2, 3, 5, 9)


@st.composite
def configs(draw, n=None, default_rates: bool = False) -> ConveyorConfig:
    """A valid configuration; with default_rates only n and lr_bias vary."""
    n = draw(st.sampled_from(SIZES)) if n is None else n
    lr_bias = draw(st.integers(0, n - 1))
    if default_rates:
        return ConveyorConfig(n=n, lr_bias=lr_bias)
    max_tiredness = draw(st.sampled_from([4.0, 0.0, 2.5, 9.0]))
    return ConveyorConfig(
        n=n,
        lr_bias=lr_bias,
        p_arrival=draw(st.sampled_from([0.8, 0.0, 1.0, 0.3])),
        max_tiredness=max_tiredness,
        fatigue_rate=draw(st.sampled_from([0.2, 0.0, 1.5])),
        rest_recovery=draw(st.sampled_from([3.0, 0.0, 0.5, 10.0])),
        failure_divisor=max(1.0, max_tiredness + draw(st.sampled_from([6.0, 0.0, 1.0, 20.0]))),
        human_follow_prob=draw(st.sampled_from([0.5, 0.0, 1.0, 0.7])),
        robot_accuracy=draw(st.sampled_from([0.8, 0.0, 1.0, 0.6])),
        step_cost=draw(st.sampled_from([1.0, 0.0, 2.5])),
        delivery_reward=draw(st.sampled_from([10.0, 1.0, -3.0])),
    )


@st.composite
def states(draw, config: ConveyorConfig, reachable: bool = False) -> ConveyorState:
    """Any valid state: positions anywhere allowed (never shared), any boxes and counters.

    With `reachable`, also one a trial can reach as far as `check_history` can tell: the
    time since rest at most the time step, the tiredness the one that count implies (any
    value a rest can leave for a count of 0); `ConveyorState.from_dict` accepts only these.
    """
    if reachable:
        return draw(_reachable_states(config))
    n = config.n
    human_pos = draw(st.sampled_from([*range(n), "drop", "human_home"]))
    robot_pos = draw(
        st.sampled_from([p for p in [*range(n), "drop", "robot_home"] if p != human_pos])
    )
    top = config.max_tiredness
    tiredness = draw(
        st.one_of(
            st.sampled_from([0.0, top, top / 2, min(3.0, top)]),
            st.floats(0.0, top, allow_nan=False, allow_infinity=False),
        )
    )
    return ConveyorState(
        belt=tuple(draw(st.lists(st.integers(0, 1), min_size=n, max_size=n))),
        human=HumanState(
            pos=human_pos,
            has_box=draw(st.booleans()),
            tiredness=tiredness,
            time_since_rest=draw(st.integers(0, 60)),
        ),
        robot=RobotState(pos=robot_pos, has_box=draw(st.booleans())),
        packed=draw(st.integers(0, 40)),
        missed=draw(st.integers(0, 40)),
        time_step=draw(st.integers(0, 40)),
    )


@st.composite
def _reachable_states(draw, config: ConveyorConfig) -> ConveyorState:
    state = draw(states(config))
    time_step = state.time_step
    since = draw(st.integers(0, time_step))
    implied = implied_tiredness(since, config)
    if implied is None:
        high = max(0.0, config.max_tiredness - config.rest_recovery)
        implied = draw(st.sampled_from([0.0, high]) | st.floats(0.0, high))
    human = replace(state.human, tiredness=implied, time_since_rest=since)
    return replace(state, human=human)


def random_play(model: ConveyorModel, rng: np.random.Generator, steps: int) -> ConveyorState:
    """The state after `steps` uniformly random joint actions from the initial state."""
    state = model.initial_state()
    for _ in range(steps):
        ra, ha = rng.integers(model.n_actions, size=2)
        state, _, _ = model.step(state, int(ra), int(ha), rng)
    return state


def _key(state: ConveyorState):
    """Everything but the tiredness (a real number, compared with a tolerance)."""
    h, r = state.human, state.robot
    return (state.belt, h.pos, h.has_box, h.time_since_rest, r.pos, r.has_box) + (
        state.packed,
        state.missed,
        state.time_step,
        state.regime,
    )


def assert_same_distribution(kernel_rows, reference: dict, tol: float = 1e-12) -> None:
    """kernel_rows: [(p, state, ...)] from the model; reference: {state: Fraction}.

    Each side must list every next state once (merged) and no impossible one; the states
    must agree, tiredness within `tol`, and their probabilities within `tol`. A reference
    state whose probability is below `tol` (a failure chance of a subnormal tiredness, say)
    may be missing from the model's list, whose float arithmetic rounds it to 0.
    """
    kernel = [(p, s) for p, s, *_ in kernel_rows]
    assert all(p > 0.0 for p, _ in kernel), f"the model lists an impossible next state: {kernel}"
    seen = [_key(s) + (s.human.tiredness,) for _, s in kernel]
    assert len(set(seen)) == len(seen), f"the model lists a next state twice: {seen}"
    unmatched = {k: (p, s) for k, (p, s) in zip(seen, kernel, strict=True)}
    for s, q in reference.items():
        match = [
            k for k in unmatched if k[:-1] == _key(s) and abs(k[-1] - s.human.tiredness) <= tol
        ]
        if not match and float(q) < tol:
            continue
        assert len(match) == 1, f"next state {s} (p = {float(q)}): the model has {len(match)}"
        p, _ = unmatched.pop(match[0])
        assert abs(p - float(q)) <= tol, f"{s}: model p = {p}, docs/scenario.md p = {float(q)}"
    assert not unmatched, (
        f"the model lists next states docs/scenario.md does not: {list(unmatched.values())}"
    )
