"""MCTS: determinism, tree bookkeeping, budgets, option errors, and plainly right choices."""

import dataclasses
import inspect

import numpy as np
import pytest

import taskstream as ts
from taskstream.allocators.mcts.allocator import MctsAllocator, MctsConfig
from taskstream.allocators.mcts.tree import E_VISITS, N_VISITS, ROOT
from taskstream.allocators.registry import check_allocator
from taskstream.conveyor import ConveyorState, HumanState, RobotState


@pytest.fixture(scope="module")
def model():
    return ts.ConveyorModel()


def _mid_state(model):
    record = ts.run_episode(
        model, ts.make_allocator("heuristic", model), "paper", seed=3, horizon=8, trace=True
    )
    return record.trace[-1].next_state


@pytest.mark.parametrize("rollout", ["random", "heuristic"])
def test_same_seed_same_decisions_and_statistics(model, rollout):
    state = _mid_state(model)
    runs = []
    for _ in range(2):
        allocator = ts.make_allocator("mcts", model, seed=11, rollout=rollout, iterations=3000)
        runs.append((allocator.act(state), allocator.last.best, allocator.last.nodes))
    assert runs[0] == runs[1]
    other = ts.make_allocator("mcts", model, seed=12, rollout=rollout, iterations=3000)
    other.act(state)
    assert other.last.best != runs[0][1]


def test_reset_replays_the_same_episode(model):
    allocator = ts.make_allocator("mcts", model, rollout="heuristic", iterations=500)
    first = ts.run_episode(model, allocator, "paper", seed=5, horizon=6, trace=True)
    second = ts.run_episode(model, allocator, "paper", seed=5, horizon=6, trace=True)
    assert [(s.robot_action, s.human_action) for s in first.trace] == [
        (s.robot_action, s.human_action) for s in second.trace
    ]


def test_tree_bookkeeping(model):
    iterations = 2000
    allocator = ts.make_allocator("mcts", model, seed=1, iterations=iterations)
    allocator.act(_mid_state(model))
    tree = allocator.tree
    assert tree.nodes[ROOT, N_VISITS] == iterations
    root = tree.root_edges()
    assert sum(visits for _, visits, _ in root) == iterations
    # UCB1 tries every joint action once before repeating any.
    assert len(root) == model.n_actions**2
    assert len({action for action, _, _ in root}) == model.n_actions**2
    # At most one node and one edge per iteration.
    assert tree.n_nodes <= iterations + 1
    assert tree.n_edges <= iterations
    # Every edge's visits are the visits of the children it led to (plus none lost).
    assert int(tree.edges[: tree.n_edges, E_VISITS].sum()) >= iterations


def test_iterations_reported_and_time_budget_stops(model):
    allocator = ts.make_allocator("mcts", model, seed=2, time_limit=0.02)
    allocator.act(model.initial_state())
    assert allocator.last.iterations > 0
    assert allocator.last.nodes <= allocator.last.iterations + 1
    assert allocator.tree.nodes[ROOT, N_VISITS] == allocator.last.iterations


def test_both_agents_pick_up_when_both_can(model):
    state = ConveyorState(
        belt=(0, 1, 0, 1, 0),
        human=HumanState(pos=1, tiredness=0.7, time_since_rest=1),
        robot=RobotState(pos=3),
        time_step=5,
    )
    allocator = ts.make_allocator("mcts", model, seed=0, rollout="heuristic", iterations=20000)
    assert allocator.act(state) == (model.action_index("pickup"), model.action_index("pickup"))


def test_exhausted_human_is_sent_to_rest(model):
    """Boxes everywhere and a human failing 40% of its actions: resting now pays off over
    the whole lookahead, provided the rollouts do not rest on their own (threshold 10)."""
    state = ConveyorState(
        belt=(0, 1, 0, 1, 1),
        human=HumanState(pos=2, tiredness=3.99, time_since_rest=40),
        robot=RobotState(pos=4),
        time_step=10,
        packed=3,
    )
    for seed in range(2):
        allocator = ts.make_allocator(
            "mcts", model, seed=seed, rollout="heuristic", iterations=20000, rest_threshold=10.0
        )
        _, human = allocator.act(state)
        assert human == model.action_index("rest")


@pytest.mark.parametrize(
    ("options", "field"),
    [
        ({"rollout": "greedy", "iterations": 10}, "rollout"),
        ({"iterations": 0}, "iterations"),
        ({"iterations": 10, "time_limit": 1.0}, "time_limit"),
        ({"time_limit": -1.0}, "time_limit"),
        ({"iterations": 10, "exploration": -1}, "exploration"),
        ({"iterations": 10, "max_depth": 0}, "max_depth"),
        ({"iterations": 10, "discount": 1.5}, "discount"),
        ({"iterations": 10, "rollout_depth": -1}, "rollout_depth"),
        ({"iterations": 10, "budget": 3}, "budget"),
    ],
)
def test_bad_options_name_the_field(model, options, field):
    with pytest.raises(ValueError, match=field) as built:
        ts.make_allocator("mcts", model, **options)
    with pytest.raises(ValueError) as checked:  # an experiment file's check, not compiling
        check_allocator("mcts", model, **options)
    assert str(checked.value) == str(built.value)


def test_the_check_builds_the_settings_the_allocator_builds(model):
    """The check (`MctsAllocator.check`) validates `MctsConfig`; the allocator builds one
    from its own keywords: their defaults must agree, or the check would pass what
    building refuses."""
    keywords = inspect.signature(MctsAllocator.__init__).parameters
    for field in dataclasses.fields(MctsConfig):
        assert keywords[field.name].default == field.default, field.name
    assert set(keywords) - {"self", "model", "seed"} == {
        f.name for f in dataclasses.fields(MctsConfig)
    }
    check_allocator("mcts", model, preset="boxpusher", rollout="heuristic")


def test_decisions_are_valid_indices_on_every_belt_length():
    for n in (1, 2, 9):
        model = ts.ConveyorModel(ts.ConveyorConfig(n=n))
        allocator = ts.make_allocator("mcts", model, seed=0, rollout="heuristic", iterations=300)
        record = ts.run_episode(model, allocator, "bernoulli", seed=1, horizon=5)
        assert record.steps == 5
        robot, human = allocator.act(model.initial_state())
        assert 0 <= robot < n + 4 and 0 <= human < n + 4


def test_root_statistics_name_actions(model):
    allocator = ts.make_allocator("mcts", model, seed=0, iterations=1000)
    allocator.act(model.initial_state())
    names = set(model.action_names)
    visits = [v for _, _, v, _ in allocator.last.best]
    assert visits == sorted(visits, reverse=True)
    for robot, human, _, mean in allocator.last.best:
        assert robot in names and human in names
        assert np.isfinite(mean)
