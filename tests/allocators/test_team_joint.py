"""The joint search for a team: one tree level an agent (allocators/joint/team_search.py)."""

from __future__ import annotations

import numpy as np
import pytest

import taskstream as ts


@pytest.mark.parametrize(
    "options",
    [
        {"iterations": 150},
        {"iterations": 150, "rollout": "random", "arms": "legal"},
        {"iterations": 100, "selection": "ucb", "arms": "all", "workers": 2},
    ],
)
def test_a_pair_with_traits_searches_the_pairs_tree(options):
    """A pair whose human has a trait of its own takes the team's loop; the same pair with
    that trait as the scenario's takes the pair's. The team's loop makes the pair's draws
    in the pair's order, so the two play the same trials."""
    own = ts.ConveyorModel(ts.ConveyorConfig(n=5, human_traits=[{"lr_bias": 3}]))
    pair = ts.ConveyorModel(ts.ConveyorConfig(n=5, lr_bias=3))
    a = ts.make_allocator("joint", own, seed=4, **options)
    b = ts.make_allocator("joint", pair, seed=4, **options)
    assert a.team and not b.team
    for seed in range(2):
        x = ts.run_episode(own, a, seed=seed, horizon=16, trace=True)
        y = ts.run_episode(pair, b, seed=seed, horizon=16, trace=True)
        assert [(s.actions["robot_0"], s.actions["human_0"]) for s in x.trace] == [
            (s.robot_action, s.human_action) for s in y.trace
        ]
        assert x.total_reward == y.total_reward
        assert a.last.best == b.last.best


def _levels(table, block, agents, level=0):
    """Check that every tried arm's visits equal its child block's total, level by level;
    return the block's total visits."""
    total = int(table.block_visits[block].sum())
    if level < agents - 1:
        for arm in np.nonzero(table.block_visits[block])[0]:
            child = table.block_child[block, arm]
            assert child >= 0
            assert _levels(table, child, agents, level + 1) == table.block_visits[block, arm]
    return total


def test_a_teams_tree_has_one_level_an_agent_and_plays_its_most_visited_arms():
    config = ts.ConveyorConfig(n=3, humans=2, robots=1, horizon=12)
    model = ts.ConveyorModel(config)
    allocator = ts.make_allocator("joint", model, seed=2, iterations=400, reuse=False)
    state = ts.TeamState.initial(config)
    actions = allocator.act(state)
    assert len(actions) == 3 and all(0 <= a < model.n_actions for a in actions)
    (worker,) = allocator.workers
    table = worker.table
    root_block = table.node_block[worker.root]
    assert _levels(table, root_block, 3) == 400  # every iteration chose at every level
    # The answer is, level by level (human_0, human_1, robot_0), the most visited arm
    # (ties: the higher mean, then the lower action).
    arms = []
    block = root_block
    for _ in range(3):
        visits, values = table.block_visits[block], table.block_value[block]
        tried = np.nonzero(visits)[0]
        arms.append(min(tried, key=lambda a: (-visits[a], -values[a] / visits[a], a)))
        block = table.block_child[block, arms[-1]]
    robot, first, second = actions
    assert (first, second, robot) == tuple(arms)
    names, visits, mean = allocator.last.best[0]
    assert len(names) == 3 and visits > 0 and np.isfinite(mean)
    assert allocator.last.iterations == 400


def test_same_seed_same_decisions():
    config = ts.ConveyorConfig(n=4, humans=2, robots=2, horizon=10)
    model = ts.ConveyorModel(config)
    runs = []
    for _ in range(2):
        allocator = ts.make_allocator("joint", model, seed=7, iterations=200)
        record = ts.run_episode(model, allocator, "bernoulli", seed=11, trace=True)
        runs.append([step.actions for step in record.trace])
    assert runs[0] == runs[1] and all(len(a) == 4 for a in runs[0])


def test_it_beats_the_rules_and_the_flat_search_on_a_team():
    """Two humans and a robot at n = 5, 16 paired trials, 1,500 iterations a decision each:
    the level-an-agent search gains on the heuristic (its rollouts' policy) and on MCTS
    over the team's joint actions, by more than two standard errors of the paired mean."""
    config = ts.ConveyorConfig(n=5, humans=2, robots=1)
    model = ts.ConveyorModel(config)
    players = {
        "joint": ts.make_allocator("joint", model, seed=0, iterations=1500),
        "mcts": ts.make_allocator(
            "mcts",
            model,
            seed=0,
            rollout="heuristic",
            iterations=1500,
            widening=0.7,
            exploration=1.5,
        ),  # fmt: skip
        "heuristic": ts.make_allocator("heuristic", model, seed=0),
    }
    totals = {
        name: np.array(
            [ts.run_episode(model, a, "bernoulli", seed=s).total_reward for s in range(16)]
        )
        for name, a in players.items()
    }
    for other in ("heuristic", "mcts"):
        gain = totals["joint"] - totals[other]
        assert gain.mean() > 2 * gain.std(ddof=1) / np.sqrt(len(gain)), (other, gain)


@pytest.mark.parametrize(
    ("option", "value"), [("outcomes", 1.0), ("common", True), ("backup", "max")]
)
def test_the_pairs_own_options_are_refused_for_a_team_in_one_line(option, value):
    model = ts.ConveyorModel(ts.ConveyorConfig(n=3, humans=2))
    with pytest.raises(ValueError, match=rf"^{option}: got {value!r} for a team; allowed: ") as e:
        ts.make_allocator("joint", model, iterations=10, **{option: value})
    assert "\n" not in str(e.value)


def test_a_full_table_degrades_without_error():
    """A table of 1 MiB fills within each decision: the search stops making nodes and
    blocks, values the walk's end by a rollout, and keeps answering a valid action an
    agent."""
    config = ts.ConveyorConfig(n=3, humans=2, robots=1, horizon=10)
    model = ts.ConveyorModel(config)
    allocator = ts.make_allocator("joint", model, seed=1, iterations=20000, max_memory_mb=1)
    limit = allocator.max_nodes
    assert limit < 20000
    record = ts.run_episode(model, allocator, "bernoulli", seed=2, horizon=4, trace=True)
    assert record.steps == 4
    table = allocator.workers[0].table
    assert table.capacity <= limit and table.n_nodes <= table.capacity
    assert table.n_blocks <= table.agents * table.capacity
    assert table.nbytes <= 1.1 * 2**20
    assert allocator.last.nodes >= 0.9 * limit  # it did fill up
    for step in record.trace:
        assert set(step.actions) == set(model.agent_names)


def test_the_oracle_refuses_a_team_before_it_compiles_anything():
    from taskstream.allocators.joint import OracleAllocator

    model = ts.ConveyorModel(ts.ConveyorConfig(n=3, humans=2))
    with pytest.raises(ValueError, match=r"^allocator 'oracle': got 2 humans and 1 robot"):
        OracleAllocator(model, iterations=10)
