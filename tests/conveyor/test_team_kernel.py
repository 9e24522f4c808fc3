"""The compiled step of a team against the readable reference (tests/reference_team.py),
written from docs/scenario.md's "A team" alone: every successor and its probability, and
sampled steps draw for draw, for teams of 1 to 3 humans and 1 to 3 robots."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from taskstream.conveyor import ConveyorConfig, kernel
from taskstream.conveyor.layout import (
    belt_column,
    get_real,
    human_column,
    robot_column,
    set_real,
    state_size,
)

from .. import reference_team as ref

TEAMS = [(h, r) for h in (1, 2, 3) for r in (1, 2, 3)]
HUMAN_TRAITS = ({"lr_bias": 1}, {"fatigue_rate": 0.5, "human_follow_prob": 0.7}, {})
ROBOT_TRAITS = ({}, {"robot_accuracy": 0.6}, {"robot_accuracy": 0.9})


def _configs(n: int, humans: int, robots: int, rules: str):
    """The package's team config and the reference's, with agents of different traits."""
    human_traits = [dict(t) for t in HUMAN_TRAITS[:humans]]
    human_traits[0]["lr_bias"] = min(1, n - 1)
    robot_traits = list(ROBOT_TRAITS[:robots])
    base = ConveyorConfig(n=n) if rules == "spec" else ConveyorConfig.preset("boxpusher", n=n)
    config = ConveyorConfig.from_dict(
        {
            **base.to_dict(),
            "humans": humans,
            "robots": robots,
            "human_traits": human_traits,
            "robot_traits": robot_traits,
        }
    )
    return config, ref.TeamConfig(base, tuple(human_traits), tuple(robot_traits))


def _row(state: ref.TeamState, humans: int, robots: int) -> np.ndarray:
    row = np.zeros(state_size(humans, robots), dtype=np.int64)
    for i, h in enumerate(state.humans):
        c = human_column(humans, i)
        row[c], row[c + 1], row[c + 3] = h.pos, h.has_box, h.time_since_rest
        set_real(row, c + 2, float(h.tiredness))
    for j, r in enumerate(state.robots):
        c = robot_column(humans, j)
        row[c], row[c + 1] = r.pos, r.has_box
    g = belt_column(humans, robots)
    row[g] = sum(1 << j for j, b in enumerate(state.belt) if b)
    row[g + 1], row[g + 2], row[g + 3] = state.packed, state.missed, state.time_step
    return row


def _state(row: np.ndarray, n: int, humans: int, robots: int) -> ref.TeamState:
    hs = []
    for i in range(humans):
        c = human_column(humans, i)
        hs.append(
            ref.TeamHuman(int(row[c]), bool(row[c + 1]), get_real(row, c + 2), int(row[c + 3]))
        )
    rs = [
        ref.TeamRobot(int(row[c]), bool(row[c + 1]))
        for c in (robot_column(humans, j) for j in range(robots))
    ]
    g = belt_column(humans, robots)
    belt = tuple((int(row[g]) >> j) & 1 for j in range(n))
    return ref.TeamState(
        tuple(hs), tuple(rs), belt, int(row[g + 1]), int(row[g + 2]), int(row[g + 3])
    )


def _pack(joint, humans: int, robots: int) -> int:
    """A joint action in the documented order (robots, then humans) packed in the kernel's
    order (humans, then robots)."""
    kernel_order = list(joint[robots:]) + list(joint[:robots])
    return sum(a << (kernel.AGENT_BITS * i) for i, a in enumerate(kernel_order))


def _reachable(config, start: np.ndarray, rng, count: int) -> list[np.ndarray]:
    """States met playing uniformly random joint actions from the start."""
    p = config.params()
    agents = config.humans + config.robots
    rows, row = [], start.copy()
    while len(rows) < count:
        if row[belt_column(config.humans, config.robots) + 3] >= 12:
            row = start.copy()
        joint = [int(a) for a in rng.integers(0, config.n + 4, agents)]
        out = np.empty_like(row)
        kernel.sample_team_step(row, out, _pack(joint, config.humans, config.robots), p, rng, -1)
        row = out
        rows.append(row.copy())
    return rows


def _joint_actions(n: int, agents: int, rng, most: int):
    every = (n + 4) ** agents
    if every <= most:
        return list(itertools.product(range(n + 4), repeat=agents))
    return [tuple(int(a) for a in rng.integers(0, n + 4, agents)) for _ in range(most)]


@pytest.mark.parametrize("rules", ["spec", "boxpusher"])
@pytest.mark.parametrize("n", [3, 5])
@pytest.mark.parametrize("humans,robots", TEAMS)
def test_team_transitions_are_the_references(humans, robots, n, rules):
    config, cfg = _configs(n, humans, robots, rules)
    p = config.params()
    k = kernel.step_constants(p)
    rng = np.random.default_rng(1000 * humans + 100 * robots + n)
    start = _row(ref.team_start(cfg), humans, robots)
    agents = humans + robots
    most = 120 if agents <= 3 else 25
    states = [start] + _reachable(config, start, rng, 5)
    size = kernel.max_team_outcomes(n, humans, robots)
    out_states = np.empty((size, len(start)), dtype=np.int64)
    out_probs = np.empty(size)
    out_events = np.empty(size, dtype=np.int64)
    for row in states:
        state = _state(row, n, humans, robots)
        assert np.array_equal(_row(state, humans, robots), row)
        for joint in _joint_actions(n, agents, rng, most):
            want = ref.team_transitions(cfg, state, joint)
            count = kernel.enumerate_team_outcomes(
                row, _pack(joint, humans, robots), p, -1, out_states, out_probs, out_events, True
            )
            got = {}
            for m in range(count):
                nxt = _state(out_states[m], n, humans, robots)
                got[nxt] = got.get(nxt, 0.0) + out_probs[m]
                reward = kernel.team_step_reward(out_states[m], p, k)
                assert reward == want[nxt][1], (joint, nxt)
            assert set(got) == set(want), (state, joint)
            for nxt, prob in got.items():
                assert prob == pytest.approx(float(want[nxt][0]), abs=1e-12), (state, joint, nxt)


@pytest.mark.parametrize("rules", ["spec", "boxpusher"])
@pytest.mark.parametrize("humans,robots", [(2, 1), (1, 2), (3, 3)])
def test_team_samples_draw_for_draw(humans, robots, rules):
    n = 5
    config, cfg = _configs(n, humans, robots, rules)
    p = config.params()
    agents = humans + robots
    row = _row(ref.team_start(cfg), humans, robots)
    actions = np.random.default_rng(7)
    for step in range(200):
        if step % 15 == 0:
            row = _row(ref.team_start(cfg), humans, robots)
        joint = tuple(int(a) for a in actions.integers(0, n + 4, agents))
        ours, theirs = np.random.default_rng(step), np.random.default_rng(step)
        out = np.empty_like(row)
        kernel.sample_team_step(row, out, _pack(joint, humans, robots), p, ours, -1)
        state = _state(row, n, humans, robots)
        want, _ = ref.team_sample(cfg, state, joint, theirs.random(2 * humans + robots + 1))
        assert _state(out, n, humans, robots) == want, (state, joint)
        row = out


def test_a_pair_row_is_the_team_row_of_one_and_one():
    config = ConveyorConfig(n=5)
    assert state_size(1, 1) == kernel.STATE_SIZE
    assert config.params().shape == (19,)
    assert kernel.step_constants(config.params()).humans == 1
