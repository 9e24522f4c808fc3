"""The allocators as the authors' code runs them (`make_allocator(..., preset="boxpusher")`):
each of the search's quirks is an option that can be switched off alone, and each changes
what it should; the rule allocators against the plain reference; determinism; presets
by name."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from taskstream.allocators import make_allocator
from taskstream.allocators.mcts import MctsAllocator, listed_order, search
from taskstream.allocators.mcts.tree import N_DEPTH
from taskstream.allocators.rules.choice import read_rule
from taskstream.conveyor import ConveyorConfig, ConveyorModel, ConveyorState, HumanState, RobotState
from taskstream.conveyor.constants import step_constants
from tests import reference

N = 5
K = N + 4
PICKUP, GOTO_DROP, PUTDOWN, REST = N, N + 1, N + 2, N + 3
PUBLISHED = Path(__file__).parents[1] / "data" / "boxpusher" / "mcts_heuristic_n5.jsonl"


@pytest.fixture(scope="module")
def model():
    return ConveyorModel(ConveyorConfig.preset("boxpusher", n=N))


@pytest.fixture(scope="module")
def mid_states(model):
    """A few published states from the middle of MCTS trials."""
    rows = [json.loads(line) for line in PUBLISHED.read_text().splitlines()]
    return [ConveyorState.from_dict(rows[k]["state"], model.config) for k in (3, 10, 17, 40)]


def mcts(model, seed=1, **options):
    return make_allocator("mcts", model, seed=seed, preset="boxpusher", **options)


def legal(s: ConveyorState, robot: int, human: int) -> bool:
    """The authors' legality of a joint action (tests/reference.py's reading)."""
    return robot in reference.legal_actions_authors(
        s.robot.pos, s.robot.has_box, s.belt, N
    ) and human in reference.legal_actions_authors(s.human.pos, s.human.has_box, s.belt, N)


def listed_legal(s: ConveyorState) -> list[int]:
    """The legal joint actions (robot * K + human) in the authors' listed order: human-major,
    each agent's actions as the code lists them."""
    agent = reference.listed_actions_authors(N)
    return [r * K + h for h in agent for r in agent if legal(s, r, h)]


def created_order(allocator) -> list[int]:
    """The root's arms in the order they were first pulled (the tree links edges newest
    first)."""
    return [a for a, _, _ in reversed(allocator.tree.root_edges())]


# --- presets and their options ---------------------------------------------------------------

PRESET_OPTIONS = {
    "legal_only": True,
    "max_depth": 1,
    "discount": 1.0,
    "root_reward": False,
    "unpulled_floor": 0.1,
    "decision": "mean",
    "entry_box": True,
    "robot_seeks_box": False,
    "robot_fallback": "lowest_free_cell",
}
SWITCHED_OFF = {
    "legal_only": False,
    "max_depth": 20,
    "discount": 0.85,
    "root_reward": True,
    "unpulled_floor": 0.0,
    "decision": "visits",
}


def test_the_mcts_preset_is_the_authors_search(model):
    settings_ = asdict(mcts(model).settings)
    for key, value in PRESET_OPTIONS.items():
        assert settings_[key] == value, key
    assert settings_["exploration"] == 10.0 and settings_["rollout_depth"] == 20


@pytest.mark.parametrize("option", sorted(SWITCHED_OFF))
def test_each_quirk_can_be_switched_off_alone(model, option):
    base = asdict(mcts(model).settings)
    changed = asdict(mcts(model, **{option: SWITCHED_OFF[option]}).settings)
    assert changed[option] == SWITCHED_OFF[option]
    assert {k for k in base if base[k] != changed[k]} == {option}


@pytest.mark.parametrize("name", ["random", "greedy", "heuristic", "mcts"])
def test_an_unknown_preset_is_a_one_line_error_naming_the_allowed(model, name):
    with pytest.raises(ValueError) as err:
        make_allocator(name, model, preset="nope")
    text = str(err.value)
    assert "\n" not in text
    assert "'nope'" in text and "'spec'" in text and "'boxpusher'" in text


@pytest.mark.parametrize("name", ["random", "greedy", "heuristic", "mcts"])
def test_every_allocator_has_the_boxpusher_preset(model, name):
    allocator = make_allocator(name, model, seed=0, preset="boxpusher", **(
        {"iterations": 10} if name == "mcts" else {}
    ))  # fmt: skip
    robot, human = allocator.act(model.initial_state())
    assert 0 <= robot < K and 0 <= human < K


# --- the rule allocators -----------------------------------------------------------------------


@st.composite
def preset_states(draw, n: int = N) -> ConveyorState:
    """A state the preset can reach: both agents anywhere (together only at rest), the
    integer tiredness its time since rest gives (0 or 1 just after a rest, as at the rest
    location)."""
    spots = [*range(n), "drop", "rest"]
    human = draw(st.sampled_from([*spots, "human_home"]))
    robot = draw(st.sampled_from([p for p in [*spots, "robot_home"] if p != human or p == "rest"]))
    since = 0 if human == "rest" else draw(st.integers(0, 15))
    config = ConveyorConfig.preset("boxpusher", n=n)
    if since == 0:
        tiredness = draw(st.integers(0, 1))
    else:
        tiredness = reference.fatigue_ruled(config, HumanState(time_since_rest=since - 1), False)[0]
    return ConveyorState(
        belt=tuple(draw(st.lists(st.integers(0, 1), min_size=n, max_size=n))),
        human=HumanState(
            pos=human, has_box=draw(st.booleans()), tiredness=tiredness, time_since_rest=since
        ),
        robot=RobotState(pos=robot, has_box=draw(st.booleans())),
        time_step=since + draw(st.integers(0, 14)),
    )


@settings(max_examples=300, deadline=None)
@given(data=st.data())
def test_the_authors_greedy_and_heuristic_equal_the_reference(data):
    n = data.draw(st.sampled_from([1, 2, 3, 5, 9]))
    s = data.draw(preset_states(n))
    bias = data.draw(st.integers(0, n - 1))
    config = ConveyorConfig.preset("boxpusher", n=n, lr_bias=bias)
    model = ConveyorModel(config)
    greedy = make_allocator("greedy", model, seed=0, preset="boxpusher")
    heuristic = make_allocator("heuristic", model, seed=0, preset="boxpusher")
    assert greedy.act(s) == reference.greedy_authors_reference(config, s)
    assert heuristic.act(s) == reference.greedy_authors_reference(config, s, rest_threshold=3)


def test_the_authors_greedy_robot_falls_back_to_goto_1_when_the_human_takes_goto_0(model):
    s = ConveyorState(belt=(0, 1, 0, 0, 0), human=HumanState(pos=3), robot=RobotState(pos=2))
    greedy = make_allocator("greedy", model, preset="boxpusher")
    assert greedy.act(s) == (1, 0)
    # with its search for a box cell on, the robot takes the other candidate, cell 4 (the
    # box assumed beyond the entry)
    seeking = make_allocator("greedy", model, preset="boxpusher", robot_seeks_box=True)
    assert seeking.act(s) == (4, 0)
    empty = ConveyorState(belt=(0,) * 5, human=HumanState(pos=3), robot=RobotState(pos=2))
    assert greedy.act(empty) == (0, 4)  # goto_{n-1} when the belt is empty; robot goto_0


def test_the_authors_heuristic_rests_from_three_and_its_robot_then_takes_goto_0(model):
    s = ConveyorState(
        belt=(0, 1, 0, 0, 0),
        human=HumanState(pos=3, tiredness=3, time_since_rest=6),
        robot=RobotState(pos=2),
        time_step=6,
    )
    heuristic = make_allocator("heuristic", model, preset="boxpusher")
    assert heuristic.act(s) == (0, REST)
    never = make_allocator("heuristic", model, preset="boxpusher", rest_threshold=None)
    assert never.act(s) == (1, 0)


# --- legal_only ----------------------------------------------------------------------------------


def test_legal_only_arms_are_legal(model, mid_states):
    for s in [model.initial_state(), *mid_states]:
        allocator = mcts(model, iterations=300, rollout="heuristic")
        robot, human = allocator.act(s)
        assert legal(s, robot, human)
        for a, _, _ in allocator.tree.root_edges():
            assert legal(s, a // K, a % K), (s, a)
        for robot_name, human_name, _, _ in allocator.last.best:
            assert legal(s, model.action_index(robot_name), model.action_index(human_name))


def test_legal_only_has_49_arms_when_neither_can_pick_or_put_down(model):
    s = model.initial_state()
    assert len(listed_legal(s)) == 49
    allocator = mcts(model, iterations=200, rollout_depth=0)
    allocator.act(s)
    assert sorted(created_order(allocator)) == sorted(listed_legal(s))


def test_legal_only_switched_off_pulls_illegal_arms(model):
    s = model.initial_state()
    allocator = mcts(model, iterations=K * K, rollout_depth=0, legal_only=False)
    allocator.act(s)
    arms = created_order(allocator)
    assert sorted(arms) == list(range(K * K))
    assert any(not legal(s, a // K, a % K) for a in arms)


def _rollout_actions(model, allocator, s, draws=400):
    row = model.encode(s)
    rng = np.random.default_rng(0)
    k = step_constants(model.params)
    o, r = search.read_settings(allocator.opts), read_rule(allocator.rule)
    return [search.rollout_action(row, model.params, k, K, o, r, rng) for _ in range(draws)]


def test_legal_only_random_rollouts_hold_no_illegal_pickup_or_putdown(model, mid_states):
    on = mcts(model, iterations=10, rollout="random")
    off = mcts(model, iterations=10, rollout="random", legal_only=False)
    illegal_off = 0
    for s in [model.initial_state(), *mid_states]:
        actions = _rollout_actions(model, on, s)
        assert all(legal(s, int(r), int(h)) for r, h in actions)
        # uniform over the legal ones: every legal action of each agent shows up
        assert {int(h) for _, h in actions} == set(
            reference.legal_actions_authors(s.human.pos, s.human.has_box, s.belt, N)
        )
        illegal_off += sum(not legal(s, int(r), int(h)) for r, h in _rollout_actions(model, off, s))
    assert illegal_off > 0


# --- max_depth ------------------------------------------------------------------------------------


def test_max_depth_1_has_no_node_below_depth_1(model, mid_states):
    for s in [model.initial_state(), *mid_states]:
        allocator = mcts(model, iterations=400, rollout="heuristic")
        allocator.act(s)
        tree = allocator.tree
        assert tree.nodes[: tree.n_nodes, N_DEPTH].max() == 1


def test_max_depth_switched_off_grows_deeper(model):
    allocator = mcts(model, iterations=400, rollout="heuristic", max_depth=20)
    allocator.act(model.initial_state())
    tree = allocator.tree
    assert tree.nodes[: tree.n_nodes, N_DEPTH].max() >= 2


# --- root_reward and discount -------------------------------------------------------------------


def _deliverable_state():
    """The human at the drop-off holding a box, never failing: its putdown packs for sure."""
    return ConveyorState(
        belt=(0, 0, 1, 0, 1),
        human=HumanState(pos="drop", has_box=True, tiredness=0, time_since_rest=0),
        robot=RobotState(pos=0, has_box=False),
        packed=1,
        time_step=3,
    )


def test_root_reward_left_out_of_the_values(model):
    s = _deliverable_state()
    allocator = mcts(model, iterations=60, rollout_depth=0)
    allocator.act(s)
    assert all(mean == 0.0 for _, _, mean in allocator.tree.root_edges())


def test_root_reward_switched_on_counts_the_root_step(model):
    s = _deliverable_state()
    allocator = mcts(model, iterations=60, rollout_depth=0, root_reward=True)
    robot, human = allocator.act(s)
    means = {a: m for a, _, m in allocator.tree.root_edges()}
    assert sorted(means) == sorted(listed_legal(s))
    for a, mean in means.items():
        packs = a % K == PUTDOWN
        assert mean == pytest.approx(-1 + 10 * (2 if packs else 1) / 4, abs=1e-12), a
    assert human == PUTDOWN  # the one arm family with the higher mean


@pytest.mark.parametrize("discount", [1.0, 0.85])
def test_discount_weighs_the_rollout_after_the_root_step(model, discount):
    """From the start no box can be packed within two steps: the one rollout step's
    reward is -1, weighted by the discount (the root step's own reward left out)."""
    allocator = mcts(model, iterations=30, rollout_depth=1, discount=discount)
    allocator.act(model.initial_state())
    means = [m for _, _, m in allocator.tree.root_edges()]
    assert len(means) == 30
    assert all(m == pytest.approx(-discount, abs=1e-12) for m in means)


# --- unpulled_floor -------------------------------------------------------------------------------


@pytest.mark.parametrize("rollout", ["random", "heuristic"])
def test_with_a_floor_few_pulls_go_in_the_listed_order(model, rollout):
    s = model.initial_state()
    order = listed_legal(s)
    assert [a for a in listed_order(N).tolist() if a in set(order)] == order
    allocator = mcts(model, iterations=12, rollout=rollout)
    allocator.act(s)
    assert created_order(allocator) == order[:12]
    assert order[0] == 0  # (goto_0, goto_0): the first pull


def test_with_a_floor_and_zero_values_every_arm_goes_in_the_listed_order(model, mid_states):
    for s in [model.initial_state(), *mid_states]:
        order = listed_legal(s)
        allocator = mcts(model, iterations=len(order), rollout_depth=0)
        allocator.act(s)
        assert created_order(allocator) == order


def test_floor_switched_off_tries_every_arm_once_in_another_order(model):
    s = model.initial_state()
    order = listed_legal(s)
    allocator = mcts(model, iterations=len(order), rollout="heuristic", unpulled_floor=0.0)
    allocator.act(s)
    arms = created_order(allocator)
    assert sorted(arms) == sorted(order)  # plain UCB1: every arm first
    assert all(v == 1 for _, v, _ in allocator.tree.root_edges())
    assert arms != order


def test_with_a_floor_a_good_arm_is_pulled_again_before_every_arm_is_tried(model, mid_states):
    """The floor lets pulled arms compete with unpulled ones at once (unlike plain UCB1)."""
    s = mid_states[2]
    allocator = mcts(model, iterations=30, rollout="heuristic")
    allocator.act(s)
    edges = allocator.tree.root_edges()
    assert len(edges) < len(listed_legal(s))
    assert max(v for _, v, _ in edges) > 1


# --- decision ---------------------------------------------------------------------------


def test_decision_mean_plays_the_highest_mean_and_visits_the_most_visited(model, mid_states):
    s = mid_states[1]
    differed = 0
    for seed in range(6):
        plays = {}
        for decision in ("mean", "visits"):
            allocator = mcts(
                model, seed=seed, iterations=150, rollout="heuristic", decision=decision
            )
            robot, human = allocator.act(s)
            edges = allocator.tree.root_edges()
            if decision == "mean":
                best = max(m for _, _, m in edges)
                assert [a for a, _, m in edges if m == best] == [robot * K + human]
            else:
                top = max(v for _, v, _ in edges)
                best = max(m for _, v, m in edges if v == top)
                chosen = [a for a, v, m in edges if v == top and m == best]
                assert chosen == [robot * K + human]
            plays[decision] = (robot, human)
        differed += plays["mean"] != plays["visits"]
    assert differed >= 1


def test_decision_mean_an_unpulled_arm_counts_zero(model):
    """Every pulled arm's mean is negative after a few random rollouts from the start, so
    the first unpulled arm in the listed order (counting 0) is played."""
    s = model.initial_state()
    allocator = mcts(model, iterations=5, rollout="random")
    robot, human = allocator.act(s)
    assert all(m < 0 for _, _, m in allocator.tree.root_edges())
    assert robot * K + human == listed_legal(s)[5]


def test_decision_mean_ties_go_to_the_first_listed_arm(model):
    """With no rollout and the root step's reward left out, every arm's mean is exactly 0:
    a tie of all the pulled arms and the unpulled ones (counting 0). The authors' code plays
    the first listed arm, (goto_0, goto_0)."""
    s = model.initial_state()
    allocator = mcts(model, iterations=20, rollout_depth=0)
    robot, human = allocator.act(s)
    assert all(m == 0.0 for _, _, m in allocator.tree.root_edges())
    assert (robot, human) == (0, 0)


# --- determinism ------------------------------------------------------------------------


@pytest.mark.parametrize("rollout", ["random", "heuristic"])
def test_same_seed_same_decision_and_statistics(model, mid_states, rollout):
    s = mid_states[0]
    runs = []
    for _ in range(2):
        allocator = mcts(model, seed=21, iterations=500, rollout=rollout)
        runs.append((allocator.act(s), allocator.last.best, allocator.last.nodes))
    assert runs[0] == runs[1]
    other = mcts(model, seed=22, iterations=500, rollout=rollout)
    other.act(s)
    assert other.last.best != runs[0][1]


def test_the_same_allocator_reset_replays_its_decisions(model, mid_states):
    allocator = mcts(model, seed=5, iterations=200, rollout="heuristic")
    first = [allocator.act(s) for s in mid_states]
    allocator.reset(5)
    assert [allocator.act(s) for s in mid_states] == first


def test_the_preset_allocator_is_an_mcts_allocator(model):
    allocator = mcts(model, iterations=10)
    assert isinstance(allocator, MctsAllocator)
    assert allocator.settings.iterations == 10
