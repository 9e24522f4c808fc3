"""The lookahead for a team: its backup against a plain expectimax over every joint action
and outcome, agents in turn against single deviations, and its refusals.

The reading below enumerates each joint action's successors with
`kernel.enumerate_team_outcomes` (what `ConveyorModel.team_transitions` calls) and scores
them as docs/lookahead.md writes the backup: the step's delivery reward plus the learnt
value after it. It never groups outcomes or contracts agents, as the backup does.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from taskstream.allocators import make_allocator
from taskstream.allocators.delivery import harmonic_tail
from taskstream.allocators.lookahead.learning import learn_values, team_learner
from taskstream.allocators.lookahead.team_backup import (
    CHOICE_EVERY,
    CHOICE_IN_TURN,
    team_backup,
    team_work,
)
from taskstream.allocators.lookahead.team_table import team_key, team_learnt_value
from taskstream.allocators.rules import SPEC_HEURISTIC
from taskstream.conveyor import ConveyorConfig, ConveyorModel, kernel
from taskstream.conveyor.layout import belt_column
from taskstream.conveyor.masks import useful_at
from taskstream.episode import run_episode

TEAMS = {
    "2h1r": ConveyorConfig(n=3, horizon=8, humans=2, robots=1),
    "1h2r-boxpusher": ConveyorConfig.preset("boxpusher", n=3, horizon=8, humans=1, robots=2),
    "own-traits": ConveyorConfig(
        n=3,
        horizon=8,
        humans=2,
        robots=1,
        human_traits=({"lr_bias": 0, "fatigue_rate": 0.5}, {"human_follow_prob": 0.6}),
        robot_traits=({"robot_accuracy": 0.7},),
    ),
    # The regime's switch enters the backup's expectation beside the arrival.
    "1h2r-bursty": ConveyorConfig(
        n=3,
        horizon=8,
        humans=1,
        robots=2,
        planner_arrivals={
            "process": "bursty",
            "calm": 0.3,
            "busy": 0.9,
            "to_busy": 0.3,
            "to_calm": 0.2,
        },
    ),
    # A pair whose agents have traits of their own takes the team's path.
    "1h1r-own": ConveyorConfig(
        n=3, horizon=8, human_traits=({"lr_bias": 2},), robot_traits=({"robot_accuracy": 0.6},)
    ),
}


def _learnt(config, choice):
    model = ConveyorModel(config)
    rule = SPEC_HEURISTIC.vector()
    learner = team_learner(model, rule, 0.3, choice, 3)
    table = learn_values(model, rule, rounds=2, states=40, explore=0.3, seed=1, learner=learner)
    return model, rule, table


def _states(model, count, seed):
    """Rows met along trajectories of uniformly drawn joint actions."""
    rng = np.random.default_rng(seed)
    config = model.config
    agents = config.humans + config.robots
    rows = []
    row = model.encode(model.initial_state())
    nxt = np.empty_like(row)
    t_at = belt_column(config.humans, config.robots) + 3
    while len(rows) < count:
        if row[t_at] >= config.horizon - 1:
            row = model.encode(model.initial_state())
        packed = 0
        for agent in range(agents):
            packed |= int(rng.integers(0, config.n + 4)) << (kernel.AGENT_BITS * agent)
        kernel.team_step_called(row, nxt, np.int64(packed), model.params, rng, -1)
        row = nxt.copy()
        rows.append(row.copy())
    return rows


def _q(model, table, row, actions):
    """The plain backup of one joint action (kernel order)."""
    p, config = model.params, model.config
    k = kernel.step_constants(p)
    packed = sum(a << (kernel.AGENT_BITS * i) for i, a in enumerate(actions))
    size = kernel.max_team_outcomes(config.n, config.humans, config.robots)
    states = np.empty((size, row.shape[0]), dtype=np.int64)
    probs = np.empty(size)
    events = np.empty(size, dtype=np.int64)
    count = kernel.enumerate_team_outcomes(row, np.int64(packed), p, -1, states, probs, events,
                                           False)  # fmt: skip
    tail = harmonic_tail(config.horizon)
    g = belt_column(config.humans, config.robots)
    total = 0.0
    for m in range(count):
        after = states[m]
        reward = (
            -config.step_cost
            + config.delivery_reward * (after[g + 1] - row[g + 1]) * tail[after[g + 3]]
        )
        future = team_learnt_value(*table, after, k, config.horizon)
        total += probs[m] * (reward + future)
    return total


def _useful(model, row):
    config = model.config
    k = kernel.step_constants(model.params)
    g = belt_column(config.humans, config.robots)
    out = []
    for agent in range(config.humans + config.robots):
        c = 4 * agent if agent < config.humans else 4 * config.humans + 2 * (agent - config.humans)
        out.append([a for a in range(config.n + 4)
                    if useful_at(row[c], row[c + 1], row[g], a, config.n, k)])  # fmt: skip
    return out


def _backup(model, rule, table, row, choice, rounds=3):
    config = model.config
    gx, tw = team_work(config.n, config.humans + config.robots, row.shape[0], True)
    tail = harmonic_tail(config.horizon)
    value, packed = team_backup(row, model.params, config.horizon, tail, *table, rule, choice,
                                rounds, gx, tw)  # fmt: skip
    actions = [(int(packed) >> (kernel.AGENT_BITS * a)) & kernel.AGENT_MASK
               for a in range(config.humans + config.robots)]  # fmt: skip
    return value, actions


@pytest.mark.parametrize("case", list(TEAMS))
def test_every_joint_action_is_the_plain_expectimax(case):
    model, rule, table = _learnt(TEAMS[case], CHOICE_EVERY)
    for row in _states(model, 6, seed=2):
        value, actions = _backup(model, rule, table, row, CHOICE_EVERY)
        useful = _useful(model, row)
        values = {joint: _q(model, table, row, joint) for joint in itertools.product(*useful)}
        assert value == pytest.approx(max(values.values()), rel=1e-9, abs=1e-9)
        assert all(a in u for a, u in zip(actions, useful, strict=True))
        assert values[tuple(actions)] == pytest.approx(value, rel=1e-9, abs=1e-9)


@pytest.mark.parametrize("case", ["2h1r", "1h2r-boxpusher"])
def test_agents_in_turn_end_where_no_agent_alone_does_better(case):
    model, rule, table = _learnt(TEAMS[case], CHOICE_IN_TURN)
    config = model.config
    for row in _states(model, 6, seed=3):
        # Each change gains, so enough rounds end where a round changes nothing.
        value, actions = _backup(model, rule, table, row, CHOICE_IN_TURN, rounds=50)
        assert _q(model, table, row, actions) == pytest.approx(value, rel=1e-9, abs=1e-9)
        best_joint, _ = _backup(model, rule, table, row, CHOICE_EVERY)
        assert value <= best_joint + 1e-9
        useful = _useful(model, row)
        for agent in range(config.humans + config.robots):
            for a in useful[agent]:
                other = list(actions)
                other[agent] = a
                assert _q(model, table, row, other) <= value + 1e-9


def test_team_keys_read_what_their_level_says():
    config = TEAMS["2h1r"]
    model = ConveyorModel(config)
    k = kernel.step_constants(model.params)
    g = belt_column(2, 1)
    for row in _states(model, 30, seed=4):
        keys = [team_key(row, k, level) for level in range(5)]
        assert [key & 7 for key in keys] == [0, 1, 2, 3, 4]
        # packed and missed are not part of any key; the time step is part of every one
        other = row.copy()
        other[g + 1] += 3
        other[g + 2] += 1
        assert [team_key(other, k, level) for level in range(5)] == keys
        later = row.copy()
        later[g + 3] += 1
        assert all(team_key(later, k, level) != keys[level] for level in range(5))
        # the second human's location counts at the finest level, its box at every level
        # but the last
        moved = row.copy()
        moved[4] = (row[4] + 1) % (config.n + 4)
        assert team_key(moved, k, 0) != keys[0] and team_key(moved, k, 4) == keys[4]
        boxed = row.copy()
        boxed[5] = 1 - row[5]
        assert all(team_key(boxed, k, level) != keys[level] for level in range(4))


def test_learning_a_team_is_deterministic_and_the_values_lead_somewhere():
    config = ConveyorConfig(n=3, horizon=10, humans=2, robots=1)
    first = _learnt(config, CHOICE_IN_TURN)[2]
    second = _learnt(config, CHOICE_IN_TURN)[2]
    assert all(np.array_equal(a, b) for a, b in zip(first, second, strict=True))
    model = ConveyorModel(config)
    options = dict(learn_states=60, learn_rounds=2)
    lookahead = make_allocator("lookahead", model, seed=0, **options)
    heuristic = make_allocator("heuristic", model, seed=0)
    totals = [
        sum(run_episode(model, a, "paper", seed=seed).total_reward for seed in range(8))
        for a in (lookahead, heuristic)
    ]
    assert totals[0] > totals[1]
    assert len(lookahead.last.best[0]) == 3 + 2  # three agents' actions, the value, nan


def test_the_kept_table_is_named_by_the_team_choice(tmp_path, monkeypatch):
    from taskstream.allocators.lookahead.learning import _kept_path

    monkeypatch.setenv("TASKSTREAM_CACHE", str(tmp_path))
    config = ConveyorConfig(n=3, humans=2, robots=1)
    rule = SPEC_HEURISTIC
    base = (5, 3000, 0.3, 0)
    paths = {_kept_path(config, rule, (*base, c, r)) for c in (1, 2) for r in (3, 4)}
    assert len(paths) == 4


def test_refusals_name_the_field():
    pair = ConveyorModel(ConveyorConfig(n=3))
    with pytest.raises(ValueError, match=r"team_choice: got 'in_turn' for a pair; allowed"):
        make_allocator("lookahead", pair, team_choice="in_turn")
    big = ConveyorModel(ConveyorConfig(n=13, humans=3, robots=3))
    with pytest.raises(ValueError, match=r"team_choice: got 'every' for a team of 3 \+ 3"):
        make_allocator("lookahead", big, team_choice="every")
    with pytest.raises(ValueError, match=r"team_choice: got 'all'; allowed: 'auto'"):
        make_allocator("lookahead", pair, team_choice="all")
    with pytest.raises(ValueError, match=r"team_rounds: got 0; allowed"):
        make_allocator("lookahead", pair, team_rounds=0)
