"""A team's trials: run_episode for any team, each agent's share of the record, and the
allocators that play a team (random, greedy, heuristic, fifo)."""

from __future__ import annotations

import re

import numpy as np
import pytest

from taskstream.allocators import make_allocator
from taskstream.allocators.rules.choice import SPEC_HEURISTIC, team_rule_action
from taskstream.allocators.rules.fifo import FifoAllocator
from taskstream.conveyor import (
    ConveyorConfig,
    ConveyorModel,
    HumanState,
    RobotState,
    TeamState,
    kernel,
)
from taskstream.conveyor.arrivals import make_arrivals
from taskstream.episode import run_episode, trial_streams

TEAMS = ((1, 1), (2, 1), (1, 2), (3, 3))
PLAYERS = ("random", "greedy", "heuristic", "fifo")


def _model(humans: int, robots: int, rules: str = "spec", n: int = 7) -> ConveyorModel:
    base = ConveyorConfig(n=n) if rules == "spec" else ConveyorConfig.preset("boxpusher", n=n)
    fields = {**base.to_dict(), "humans": humans, "robots": robots}
    if humans > 1:
        fields["human_traits"] = [{}, {"lr_bias": 4, "fatigue_rate": 0.5}, {"lr_bias": 1}][:humans]
    return ConveyorModel(ConveyorConfig.from_dict(fields))


@pytest.mark.parametrize("rules", ["spec", "boxpusher"])
@pytest.mark.parametrize(("humans", "robots"), TEAMS)
def test_each_agents_share_adds_up_to_the_trial(humans, robots, rules):
    model = _model(humans, robots, rules)
    for name in PLAYERS:
        record = run_episode(model, make_allocator(name, model, seed=2), seed=5, horizon=40)
        assert [a.name for a in record.agents] == list(model.agent_names)
        assert sum(a.delivered for a in record.agents) == record.packed == sum(record.deliveries)
        assert sum(a.yields for a in record.agents) == record.collisions
        assert sum(a.failures for a in record.agents) == record.human_failures
        humans_rests = sum(a.rests for a in record.agents if a.name.startswith("human"))
        assert humans_rests == record.human_rests
        assert all(a.failures == 0 for a in record.agents if a.name.startswith("robot"))
        assert all(a.delivered <= a.picked + 1 for a in record.agents)
        metrics = record.agent_metrics()
        assert metrics[f"human_{humans - 1}.delivered"] == record.agents[-1].delivered
        again = run_episode(model, make_allocator(name, model, seed=2), seed=5, horizon=40)
        assert again.total_reward == record.total_reward and again.agents == record.agents


@pytest.mark.parametrize(("humans", "robots"), [(2, 1), (1, 2), (3, 3)])
def test_a_teams_trial_is_the_models_steps(humans, robots):
    """run_episode against ConveyorModel.team_step fed the trial's streams by hand."""
    model = _model(humans, robots)
    seed, horizon = 11, 30
    record = run_episode(
        model, make_allocator("heuristic", model, seed=0), seed=seed, horizon=horizon, trace=True
    )
    arrivals_rng, outcomes_rng, allocator_seed = trial_streams(seed)
    bits = make_arrivals("bernoulli", model.config.p_arrival).draw(horizon, arrivals_rng)
    allocator = make_allocator("heuristic", model, seed=0)
    allocator.reset(allocator_seed)
    state, total = model.initial_state(), 0.0
    for t in range(horizon):
        actions = allocator.act(state)
        step = record.trace[t]
        assert step.state == state
        assert step.actions == dict(
            zip(model.agent_names, map(model.action_name, actions), strict=True)
        )
        state, reward, info = model.team_step(state, actions, outcomes_rng, arrival=int(bits[t]))
        assert step.next_state == state and step.info == info and step.reward == reward
        total += reward
    assert total == pytest.approx(record.total_reward, abs=1e-12)


@pytest.mark.parametrize("name", PLAYERS)
def test_a_pair_with_traits_plays_as_the_pair(name):
    """A pair whose human has a trait of its own takes the team's path (its kernel, its rule
    and its trial loop); the same pair with that trait as the scenario's takes the pair's.
    They meet the same draws, so their trials are the same."""
    own = ConveyorModel(ConveyorConfig(n=7, human_traits=[{"lr_bias": 4}]))
    pair = ConveyorModel(ConveyorConfig(n=7, lr_bias=4))
    assert own.config.has_team_block and not pair.config.has_team_block
    for seed in range(4):
        a = run_episode(own, make_allocator(name, own, seed=seed), seed=seed, horizon=50)
        b = run_episode(pair, make_allocator(name, pair, seed=seed), seed=seed, horizon=50)
        assert a.metrics() | {"decision_seconds": 0} == b.metrics() | {"decision_seconds": 0}
        assert a.agents == b.agents and a.deliveries == b.deliveries


def test_a_pairs_record_has_its_two_agents():
    model = ConveyorModel(ConveyorConfig(n=5))
    record = run_episode(model, make_allocator("heuristic", model, seed=1), seed=3)
    robot, human = record.agents
    assert (robot.name, human.name) == ("robot_0", "human_0")
    assert robot.delivered + human.delivered == record.packed
    assert (robot.rests, human.rests) == (record.robot_rests, record.human_rests)
    assert robot.yields == record.collisions
    assert "agents" not in record.metrics()


def test_a_bad_joint_action_is_refused_in_one_line():
    model = _model(2, 1)

    class Short:
        def act(self, state):
            return ("rest", "rest")

    with pytest.raises(
        ValueError,
        match=r"returned \('rest', 'rest'\); allowed: one action an "
        r"agent in the order robot_0, human_0, human_1",
    ):
        run_episode(model, Short(), seed=0)

    class ByName:
        def act(self, state):
            return {"robot_0": "rest", "human_0": 2, "human_1": "goto_drop"}

    assert run_episode(model, ByName(), seed=0, horizon=3).steps == 3


def test_no_two_agents_chase_one_box():
    """The team rule sends each agent to a cell no agent before it was sent to."""
    for humans, robots in [(2, 1), (1, 2), (3, 3)]:
        model = _model(humans, robots, n=9)
        rule = SPEC_HEURISTIC.vector()
        rng = np.random.default_rng(humans * 10 + robots)
        state = model.initial_state()
        for _ in range(300):
            row = model.encode(state)
            packed = team_rule_action(row, model.params, rule)
            agents = humans + robots
            cells = [int(kernel.agent_value(packed, a)) for a in range(agents)]
            sent = [c for c in cells if c < model.n]
            assert len(sent) == len(set(sent)), (state, cells)
            actions = [int(a) for a in rng.integers(0, model.n_actions, agents)]
            state, _, _ = model.team_step(state, actions, rng)
            if state.time_step >= 30:
                state = model.initial_state()


def _team_state(n, belt, humans, robots):
    return TeamState(
        belt=tuple(belt),
        humans=tuple(HumanState(pos=p, has_box=b) for p, b in humans),
        robots=tuple(RobotState(pos=p, has_box=b) for p, b in robots),
        time_step=3,
    )


def test_fifo_dispatches_as_documented():
    model = _model(2, 2, n=9)
    fifo = FifoAllocator(model, seed=0)
    n = 9
    names = model.agent_names  # robot_0, robot_1, human_0, human_1
    # Two carriers and one putting down: the drop-off is taken, both carriers wait.
    state = _team_state(n, [0] * n, [("drop", True), (2, True)], [(5, True), ("home", False)])
    chosen = dict(zip(names, fifo.act(state), strict=True))
    assert chosen == {"human_0": n + 2, "human_1": n + 3, "robot_0": n + 3, "robot_1": n + 3}
    # Nobody at the drop-off: the carrier closest to it goes (the drop-off is at column 4).
    state = _team_state(n, [0] * n, [(0, True), (1, False)], [(5, True), ("home", False)])
    chosen = dict(zip(names, fifo.act(state), strict=True))
    assert chosen["robot_0"] == n + 1 and chosen["human_0"] == n + 3
    # Boxes at 3 and 7: the one leaving first (next step at 2) to the closest free agent.
    belt = [0] * n
    belt[3] = belt[7] = 1
    state = _team_state(n, belt, [(0, False), (8, False)], [("home", False), ("home", False)])
    chosen = dict(zip(names, fifo.act(state), strict=True))
    assert chosen["human_0"] == 2 and chosen["human_1"] == 6
    assert chosen["robot_0"] == chosen["robot_1"] == n + 3
    # An empty-handed agent at a box's cell picks it up.
    state = _team_state(n, belt, [(3, False), (8, False)], [("home", False), ("home", False)])
    assert dict(zip(names, fifo.act(state), strict=True))["human_0"] == n
    # A pair's state is played too.
    pair = ConveyorModel(ConveyorConfig(n=5))
    assert len(FifoAllocator(pair).act(pair.initial_state())) == 2
    with pytest.raises(ValueError, match="^target: got 'soon'; allowed: 'next_step_cell', "):
        FifoAllocator(pair, target="soon")


def test_the_exact_solvers_refuse_a_team():
    from taskstream.exact import build_space, clairvoyant_bound, solve

    team = ConveyorConfig(n=3, humans=2)
    tail = (
        "got 2 humans and 1 robot; allowed: one of each for now (ConveyorModel.team_transitions "
        "and team_step step a team)"
    )
    with pytest.raises(ValueError, match="^the exact solver: " + re.escape(tail) + "$"):
        solve(team)
    with pytest.raises(ValueError, match="^the exact solver: "):
        build_space(team)
    with pytest.raises(ValueError, match="^the clairvoyant bound: " + re.escape(tail) + "$"):
        clairvoyant_bound(team)
