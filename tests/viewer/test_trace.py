"""The trace format (docs/viewer.md): written, read back, checked; events derived."""

from __future__ import annotations

import json

import pytest

import taskstream as ts
from taskstream.viewer import EVENTS, TraceFormatError, read_trace, record_trial, write_trace
from taskstream.viewer.html import page, parting_step


@pytest.fixture(scope="module")
def model():
    return ts.ConveyorModel(ts.ConveyorConfig(n=5))


@pytest.fixture(scope="module")
def trial(model):
    allocator = ts.make_allocator("mcts", model, seed=3, rollout="heuristic", iterations=200)
    return record_trial(model, allocator, "paper", 3, name="mcts", options={"iterations": 200})


def test_a_trace_holds_every_step_and_the_root(trial, model):
    t, record = trial
    assert t.header["steps"] == len(t.steps) == model.config.horizon
    assert t.header["seed"] == 3 and t.header["config"] == model.config.to_dict()
    for k, (step, traced) in enumerate(zip(t.steps, record.trace, strict=True), start=1):
        assert step["step"] == k
        assert step["state"] == traced.state.to_dict()
        assert step["next_state"] == traced.next_state.to_dict()
        assert (step["robot_action"], step["human_action"]) == (
            traced.robot_action,
            traced.human_action,
        )
        assert step["root"] and step["root"][0]["visits"] >= step["root"][-1]["visits"]
    assert t.steps[-1]["total"] == pytest.approx(record.total_reward)


def test_the_same_seed_replays_the_same_trial(trial, model):
    again = ts.make_allocator("mcts", model, seed=3, rollout="heuristic", iterations=200)
    t2, _ = record_trial(model, again, "paper", 3, name="mcts")
    assert t2.steps == trial[0].steps
    assert parting_step([trial[0], t2]) is None


def test_drift_and_robot_error_are_where_the_agent_landed_elsewhere(trial):
    seen = set()
    for step in trial[0].steps:
        seen.update(step["events"])
        human, robot = step["human_action"], step["robot_action"]
        landed = step["next_state"]
        if "drift" in step["events"]:
            assert human.startswith("goto_") and landed["human"]["pos"] != int(human[5:])
            assert "human_failed" not in step["events"]
        if "robot_error" in step["events"]:
            assert robot.startswith("goto_") and landed["robot"]["pos"] != int(robot[5:])
            assert "collision" not in step["events"]
        assert set(step["events"]) <= set(EVENTS)
    assert seen  # something happens in 30 steps


def test_write_then_read_gives_the_trials_back(trial, tmp_path):
    path = tmp_path / "t.jsonl"
    write_trace([trial[0], trial[0]], path)
    lines = path.read_text().splitlines()
    assert len(lines) == 2 * 31
    assert json.loads(lines[0])["format"] == "taskstream-trace"
    back = read_trace(path)
    assert [b.steps for b in back] == [trial[0].steps] * 2
    assert back[0].header["allocator"]["name"] == "mcts"


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda ls: ["not json"] + ls[1:], "line 1: not JSON"),
        (lambda ls: ls[1:], "line 1: the first line must be a header"),
        (lambda ls: ls[:-1], "announces 30 steps but has 29"),
        (lambda ls: [ls[0].replace("taskstream-trace", "other")] + ls[1:], "format 'other'"),
        (lambda ls: [ls[0], ls[2]] + ls[3:], "line 2: step 2; expected 1"),
        (lambda ls: [ls[0], ls[1].replace('"reward"', '"prize"')] + ls[2:], "step lacks"),
        (lambda ls: [ls[0], ls[1].replace('"belt": [', '"belt": [7, ')] + ls[2:], "state"),
        (lambda ls: [], "empty"),
    ],
)
def test_a_file_not_in_the_format_is_one_line_naming_what_is_wrong(trial, tmp_path, edit, message):
    path = tmp_path / "t.jsonl"
    write_trace([trial[0]], path)
    path.write_text("\n".join(edit(path.read_text().splitlines())))
    with pytest.raises(TraceFormatError, match=message) as err:
        read_trace(path)
    assert "\n" not in str(err.value)


def test_the_page_is_self_contained(trial):
    text = page([trial[0]])
    assert "<script src" not in text and "<link" not in text
    assert "http://" not in text.replace("http://www.w3.org/2000/svg", "")
    assert "https://" not in text
    assert "Content-Security-Policy" in text


def test_a_start_step_out_of_range_is_refused(trial):
    with pytest.raises(ValueError, match=r"step: got 31; allowed: an integer 0 \.\. 30"):
        page([trial[0]], start=31)


def test_the_places_are_where_render_puts_them_with_the_shared_rest_under_the_authors_rules():
    from taskstream.conveyor.render import grid_position
    from taskstream.viewer.html import layout

    spec = layout(ts.ConveyorConfig(n=7))
    assert spec["places"] == {"human_home": [0, 3], "drop": [3, 3], "robot_home": [6, 3]}
    authors = layout(ts.ConveyorConfig.preset("boxpusher", n=7))
    assert authors["places"]["rest"] == list(grid_position("rest", 7)) == [5, 3]
