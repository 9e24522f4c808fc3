"""MCTS over a team's joint actions (allocators/mcts/team_search.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import taskstream as ts
from taskstream.allocators.mcts.allocator import coprime_stride
from taskstream.allocators.mcts.tree import N_VISITS, ROOT

TEAM = ts.ConveyorConfig(n=3, humans=1, robots=2, horizon=12)


def test_every_arm_is_tried_once_before_any_twice():
    """One human and two robots at n = 3: 7^3 = 343 joint actions. A one-level search of
    343 iterations tries each exactly once, in the stride's cycle from a random offset,
    so the stride must be coprime to their number."""
    model = ts.ConveyorModel(TEAM)
    arms = model.n_actions**3
    allocator = ts.make_allocator("mcts", model, seed=3, iterations=arms, max_depth=1,
                                  expand_first="random")  # fmt: skip
    allocator.act(ts.TeamState.initial(TEAM))
    root = allocator.tree.root_edges()
    assert allocator.tree.nodes[ROOT, N_VISITS] == arms
    assert len(root) == arms and all(visits == 1 for _, visits, _ in root)
    every = {
        model.joint_action((r0, r1, h))
        for r0 in range(model.n_actions)
        for r1 in range(model.n_actions)
        for h in range(model.n_actions)
    }
    assert {action for action, _, _ in root} == every


@pytest.mark.parametrize("arms", [7**3, 9**4, 17**6, 2, 12])
def test_the_stride_is_coprime_to_the_number_of_arms(arms):
    stride = coprime_stride(arms)
    assert 1 <= stride < max(arms, 2)
    assert math.gcd(stride, arms) == 1  # so i * stride mod arms visits every arm once
    assert len({(i * stride) % arms for i in range(min(arms, 5000))}) == min(arms, 5000)


def test_legal_only_tries_only_legal_joint_actions_and_all_of_them():
    config = ts.ConveyorConfig(n=3, humans=2, robots=1, horizon=12)
    model = ts.ConveyorModel(config)
    state = ts.TeamState.from_dict(
        {
            "humans": [{"pos": 1, "has_box": False, "tiredness": 0.0, "time_since_rest": 0},
                       {"pos": "drop", "has_box": True, "tiredness": 0.0,
                        "time_since_rest": 0}],
            "robots": [{"pos": 2, "has_box": False}],
            "belt": [0, 1, 1], "packed": 0, "missed": 0, "time_step": 3,
        },
        config,
    )  # fmt: skip
    # The human at cell 1 may pick up, the one at the drop put down, the robot pick up:
    # each agent has n + 3 legal actions.
    legal = (model.n + 3) ** 3
    allocator = ts.make_allocator("mcts", model, seed=0, iterations=legal + 50, max_depth=1,
                                  legal_only=True)  # fmt: skip
    allocator.act(state)
    root = [a for a, _, _ in allocator.tree.root_edges()]
    assert len(root) == len(set(root)) == legal
    for packed in root:
        robot, first, second = model.agent_actions(packed)  # robots first
        assert first != model.n + 2 and second != model.n  # the illegal ones left out
        assert robot != model.n + 2  # the robot holds nothing: no putdown


def test_same_seed_same_decisions_and_a_tuple_an_agent():
    config = ts.ConveyorConfig(n=4, humans=2, robots=2, horizon=10)
    model = ts.ConveyorModel(config)
    runs = []
    for _ in range(2):
        allocator = ts.make_allocator("mcts", model, seed=7, rollout="heuristic",
                                      iterations=300, widening=0.7)  # fmt: skip
        record = ts.run_episode(model, allocator, "bernoulli", seed=11, trace=True)
        runs.append([step.actions for step in record.trace])
    assert runs[0] == runs[1]
    assert all(len(actions) == 4 for actions in runs[0])


def test_it_beats_the_rules_it_rolls_out_on_a_team():
    """Two humans and a robot at n = 5, 16 paired trials: the search with heuristic
    rollouts gains on the heuristic itself (its rollout policy), by more than two standard
    errors of the paired mean, and beats random play in every trial."""
    config = ts.ConveyorConfig(n=5, humans=2, robots=1)
    model = ts.ConveyorModel(config)
    search = ts.make_allocator("mcts", model, seed=0, rollout="heuristic", iterations=1500,
                               widening=0.7, exploration=1.5)  # fmt: skip
    totals = {}
    for name, allocator in (
        ("mcts", search),
        ("heuristic", ts.make_allocator("heuristic", model, seed=0)),
        ("random", ts.make_allocator("random", model, seed=0)),
    ):
        totals[name] = np.array(
            [ts.run_episode(model, allocator, "bernoulli", seed=s).total_reward for s in range(16)]
        )
    gain = totals["mcts"] - totals["heuristic"]
    assert gain.mean() > 2 * gain.std(ddof=1) / np.sqrt(len(gain))
    assert (totals["mcts"] > totals["random"]).all()


def test_a_team_too_large_to_index_is_refused_in_one_line():
    config = ts.ConveyorConfig(n=13, humans=4, robots=4)
    with pytest.raises(ValueError, match=r"^allocator 'mcts': got 4 humans and 4 robots at n = 13"):
        ts.make_allocator("mcts", ts.ConveyorModel(config), iterations=10)


def test_a_pair_with_traits_of_its_own_is_searched_as_a_team():
    """A pair whose human has traits of its own runs the team's loop and answers in the
    pair's form, (robot, human), with root statistics named likewise."""
    config = ts.ConveyorConfig(n=4, human_traits=[{"fatigue_rate": 2.0}])
    model = ts.ConveyorModel(config)
    allocator = ts.make_allocator("mcts", model, seed=0, iterations=200)
    assert allocator.team
    robot, human = allocator.act(ts.TeamState.initial(config))
    assert 0 <= robot < model.n_actions and 0 <= human < model.n_actions
    r, h, visits, mean = allocator.last.best[0]
    assert r in model.action_names and h in model.action_names and visits > 0
