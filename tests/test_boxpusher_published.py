"""The paper's published trajectories (tests/data/boxpusher/*.jsonl, the authors' code's
printed trials at n = 5) under `ConveyorConfig.preset("boxpusher")`: every printed step is
a transition of the model (and of the plain reference) with its printed reward, and the
authors' greedy and heuristic choose what the greedy trials printed."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from taskstream.allocators import make_allocator
from taskstream.conveyor import ConveyorConfig, ConveyorModel, ConveyorState
from taskstream.conveyor.arrivals import BOXPUSHER_SEQUENCE
from tests import reference

DATA = Path(__file__).parent / "data" / "boxpusher"
FILES = ("random_n5", "greedy_n5", "mcts_heuristic_n5")
#: Entries 1..30 of the authors' arrival list, step 1 first (docs/scenario.md, rule 8).
ARRIVALS = "111111111111111011110111011101"
TOL = 1e-9


@pytest.fixture(scope="module")
def model():
    return ConveyorModel(ConveyorConfig.preset("boxpusher", n=5))


@pytest.fixture(scope="module")
def published(model):
    """{file: [(row, state, next state or None)]}, parsed once."""
    out = {}
    for name in FILES:
        rows = [json.loads(line) for line in (DATA / f"{name}.jsonl").read_text().splitlines()]
        states = [ConveyorState.from_dict(row["state"], model.config) for row in rows]
        steps = []
        for k, row in enumerate(rows):
            last = row["step"] == 30
            if not last:
                nxt = rows[k + 1]
                assert (nxt["trial"], nxt["step"]) == (row["trial"], row["step"] + 1)
            steps.append((row, states[k], None if last else states[k + 1]))
        out[name] = steps
    return out


def test_the_arrivals_are_the_authors_list():
    assert BOXPUSHER_SEQUENCE == ARRIVALS
    assert ARRIVALS.count("1") == 26 and ARRIVALS[:29].count("1") == 25


def test_the_files_hold_fifty_trials_of_thirty_steps(published):
    for name in FILES:
        steps = published[name]
        assert len(steps) == 50 * 30, name
        assert {row["trial"] for row, _, _ in steps} == set(range(1, 51))
        for row, s, _ in steps:
            assert s.time_step == row["step"] - 1


def test_every_trial_starts_where_the_preset_starts(model, published):
    for name in FILES:
        for row, s, _ in published[name]:
            if row["step"] == 1:
                assert s == model.initial_state(), (name, row["trial"])


@pytest.mark.parametrize("name", FILES)
def test_every_published_step_is_a_transition_with_its_reward(model, published, name):
    for row, s, nxt in published[name]:
        bit = int(ARRIVALS[row["step"] - 1])
        where = f"{name} trial {row['trial']} step {row['step']}"
        ra, ha = row["robot_action"], row["human_action"]
        rows = model.transitions(s, ra, ha, arrival=bit)
        if nxt is not None:
            match = [(p, r) for p, x, r in rows if x == nxt]
            assert len(match) == 1 and match[0][0] > 0, f"{where}: {nxt} not among {rows}"
            assert match[0][1] == pytest.approx(row["reward"], abs=TOL), where
        else:  # the state after step 30 is not printed; its reward is
            assert any(p > 0 and abs(r - row["reward"]) <= TOL for p, _, r in rows), where


@pytest.mark.parametrize("name", FILES)
def test_every_published_step_is_a_transition_of_the_reference(model, published, name):
    for row, s, nxt in published[name]:
        if nxt is None:
            continue
        bit = int(ARRIVALS[row["step"] - 1])
        ra, ha = model.action_index(row["robot_action"]), model.action_index(row["human_action"])
        dist = reference.step_distribution_ruled(model.config, s, ra, ha, bit)
        assert dist.get(nxt, 0) > 0, f"{name} trial {row['trial']} step {row['step']}"
        assert reference.reward(model.config, nxt) == pytest.approx(row["reward"], abs=TOL)


def _published_action(model, row):
    return model.action_index(row["robot_action"]), model.action_index(row["human_action"])


def test_the_authors_greedy_chooses_every_published_joint_action(model, published):
    greedy = make_allocator("greedy", model, preset="boxpusher")
    for row, s, _ in published["greedy_n5"]:
        expected = _published_action(model, row)
        where = f"trial {row['trial']} step {row['step']}: {s}"
        assert greedy.act(s) == expected, where
        assert reference.greedy_authors_reference(model.config, s) == expected, where


def test_the_authors_heuristic_on_the_greedy_trials(model, published):
    """The same as greedy below tiredness 3; from 3 on it rests the human, and its robot
    takes the rule's fallback given that rest (goto_0 unless a chore applies)."""
    heuristic = make_allocator("heuristic", model, preset="boxpusher")
    rest = model.action_index("rest")
    tired = 0
    for row, s, _ in published["greedy_n5"]:
        where = f"trial {row['trial']} step {row['step']}: {s}"
        robot, human = heuristic.act(s)
        assert (robot, human) == reference.greedy_authors_reference(
            model.config, s, rest_threshold=3
        ), where
        if s.human.tiredness < 3:
            assert (robot, human) == _published_action(model, row), where
        else:
            tired += 1
            assert human == rest, where
            published_robot, published_human = _published_action(model, row)
            if published_human != 0:  # the greedy robot's fallback did not depend on it
                assert robot == published_robot, where
    assert tired > 100  # the greedy human never rests, so it gets tired often
