"""`taskstream decide`: a state in as JSON, one joint action out as JSON."""

from __future__ import annotations

import io
import json

import pytest

import taskstream as ts
from tests.test_cli import run_main

STATE = {
    "time_step": 3,
    "belt": [0, 1, 0, 1, 1],
    "packed": 0,
    "missed": 0,
    "human": {"pos": 1, "has_box": False, "tiredness": 1.319, "time_since_rest": 2},
    "robot": {"pos": 3, "has_box": False},
}


def test_decide_answers_what_the_allocator_answers(tmp_path, capsys):
    path = tmp_path / "state.json"
    path.write_text(json.dumps(STATE))
    argv = ["decide", str(path), "--rollout", "heuristic", "--iterations", "500", "--seed", "4"]
    code, out, err = run_main(argv, capsys)
    assert code == 0, err
    answer = json.loads(out)
    model = ts.ConveyorModel()
    allocator = ts.make_allocator("mcts", model, seed=4, rollout="heuristic", iterations=500)
    robot, human = allocator.act(model.state_from_dict(STATE))
    assert (answer["robot"], answer["human"]) == (
        model.action_name(robot),
        model.action_name(human),
    )
    assert answer["iterations"] == 500
    assert answer["best"][0]["visits"] >= answer["best"][-1]["visits"]


def test_decide_reads_standard_input(monkeypatch, capsys):
    monkeypatch.setattr("sys.stdin", io.StringIO(json.dumps(STATE)))
    code, out, _ = run_main(["decide", "--allocator", "heuristic"], capsys)
    assert code == 0
    assert json.loads(out)["human"] == "pickup"  # Algorithm 1: at a box, empty-handed


@pytest.mark.parametrize(
    ("text", "says"),
    [
        ("not json", "STATE: not JSON"),
        (json.dumps({**STATE, "belt": [0, 1]}), "belt"),
        (json.dumps({**STATE, "robot": {"pos": 1, "has_box": False}}), "never share"),
    ],
)
def test_bad_states_are_one_line(monkeypatch, capsys, text, says):
    monkeypatch.setattr("sys.stdin", io.StringIO(text))
    code, _, err = run_main(["decide", "--allocator", "heuristic"], capsys)
    assert code == 2
    assert err.count("\n") == 1 and says in err, err


def test_decide_takes_a_teams_state(tmp_path, capsys):
    config = ts.ConveyorConfig(n=5, humans=2, robots=2)
    model = ts.ConveyorModel(config)
    state = ts.TeamState.initial(config).to_dict()
    state.update(time_step=2, belt=[0, 0, 1, 0, 1])
    path = tmp_path / "team.json"
    path.write_text(json.dumps(state))
    argv = ["decide", str(path), "--allocator", "fifo", "--humans", "2", "--robots", "2",
            "--n", "5"]  # fmt: skip
    code, out, err = run_main(argv, capsys)
    assert code == 0, err
    answer = json.loads(out)
    expected = ts.make_allocator("fifo", model).act(model.state_from_dict(state))
    assert list(answer["actions"]) == ["robot_0", "robot_1", "human_0", "human_1"]
    assert list(answer["actions"].values()) == [model.action_name(a) for a in expected]
    code, out, err = run_main(argv[:3] + ["mcts", "--iterations", "200"] + argv[4:], capsys)
    assert code == 0, err
    answer = json.loads(out)
    assert answer["iterations"] == 200 and list(answer["actions"]) == list(model.agent_names)
    best = answer["best"][0]
    assert list(best["actions"]) == list(model.agent_names) and best["visits"] > 0
    code, out, err = run_main(argv[:3] + ["joint", "--iterations", "200"] + argv[4:], capsys)
    assert code == 0, err
    answer = json.loads(out)
    assert answer["iterations"] == 200 and list(answer["actions"]) == list(model.agent_names)
    assert list(answer["best"][0]["actions"]) == list(model.agent_names)
    learning = ["--learn-states", "30", "--learn-rounds", "1"]
    code, out, err = run_main(argv[:3] + ["lookahead", *learning] + argv[4:], capsys)
    assert code == 0, err
    answer = json.loads(out)
    assert list(answer["actions"]) == list(model.agent_names) and answer["deepened"] == 0
    (best,) = answer["best"]
    assert best["actions"] == answer["actions"] and best["two_step"] is None
    code, out, err = run_main(argv[:3] + ["oracle"] + argv[4:], capsys)
    assert code == 2 and "allocator 'oracle': got 2 humans and 2 robots" in err


def test_decide_gives_the_lookaheads_reasons_for_a_pair(tmp_path, capsys):
    path = tmp_path / "pair.json"
    path.write_text(json.dumps(ts.ConveyorModel(ts.ConveyorConfig(n=4)).initial_state().to_dict()))
    argv = ["decide", str(path), "--allocator", "lookahead", "--n", "4", "--learn-states", "30",
            "--learn-rounds", "1", "--deepen", "2"]  # fmt: skip
    code, out, err = run_main(argv, capsys)
    assert code == 0, err
    answer = json.loads(out)
    assert answer["deepened"] == 2
    deepened = [b for b in answer["best"] if b["two_step"] is not None]
    assert len(deepened) == 2 and answer["best"][-1]["two_step"] is None
    chosen = max(deepened, key=lambda b: b["two_step"])  # the best two-step value is played
    assert (chosen["robot"], chosen["human"]) == (answer["robot"], answer["human"])
