"""`taskstream episode --html/--gif/--trace/--compare/--replay`, as a user types them."""

from __future__ import annotations

import pytest
from PIL import Image

from taskstream.cli import main
from taskstream.viewer import read_trace


def test_html_trace_and_gif_of_one_trial(tmp_path, capsys):
    html, trace, gif = tmp_path / "t.html", tmp_path / "t.jsonl", tmp_path / "t.gif"
    argv = ["episode", "--allocator", "heuristic", "--html", str(html), "--trace", str(trace)]
    assert main(argv + ["--gif", str(gif), "--seed", "4"]) == 0
    out = capsys.readouterr().out
    assert f"viewer: {html}" in out and "total reward" in out
    (trial,) = read_trace(trace)
    assert trial.header["seed"] == 4 and trial.header["allocator"]["name"] == "heuristic"
    assert '"taskstream-trace"' in html.read_text()
    with Image.open(gif) as image:
        assert image.n_frames == len(trial.steps) + 1


def test_compare_gives_each_flag_to_the_allocators_that_have_it(tmp_path, capsys):
    trace = tmp_path / "c.jsonl"
    argv = ["episode", "--compare", "heuristic", "mcts,iterations=50", "--rollout", "heuristic"]
    assert main(argv + ["--rest-threshold", "3", "--trace", str(trace)]) == 0
    a, b = read_trace(trace)
    assert a.header["allocator"]["options"] == {"rest_threshold": 3.0}
    assert b.header["allocator"]["options"] == {
        "rollout": "heuristic",
        "rest_threshold": 3.0,
        "iterations": 50,
    }
    assert a.steps[0]["state"] == b.steps[0]["state"]
    assert "paths part at step" in capsys.readouterr().out or a.steps == b.steps


def test_the_same_allocator_twice_with_options_of_its_own(tmp_path, capsys):
    html = tmp_path / "c.html"
    argv = ["episode", "--compare", "mcts,iterations=20", "mcts,iterations=400", "--n", "4"]
    assert main(argv + ["--html", str(html)]) == 0
    out = capsys.readouterr().out
    assert "A: mcts (iterations=20)" in out and "B: mcts (iterations=400)" in out


def test_replay_draws_a_trace_file(tmp_path, capsys):
    trace, html = tmp_path / "t.jsonl", tmp_path / "t.html"
    assert main(["episode", "--trace", str(trace)]) == 0
    assert main(["episode", "--replay", str(trace), "--html", str(html), "--step", "3"]) == 0
    assert '"start":3' in html.read_text()


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--allocator", "nope", "--html", "x.html"], "unknown name 'nope'"),
        (["--compare", "heuristic", "nope"], "--compare: allocator: unknown name 'nope'"),
        (["--compare", "heuristic", "mcts,iterations"], "allowed: NAME or NAME,key=value"),
        (["--compare", "heuristic", "mcts,iterations=many"], "--compare mcts,iterations=many: got"),
        (["--html", "x.html", "--step", "31"], "--step: got 31; allowed: 0 .. 30"),
        (["--replay", "bad.jsonl"], "--replay: bad.jsonl, line 1: not JSON"),
        (["--replay", "missing.jsonl"], "--replay: cannot read 'missing.jsonl'"),
    ],
)
def test_bad_input_is_one_line(tmp_path, monkeypatch, capsys, argv, message):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bad.jsonl").write_text("{oops\n")
    assert main(["episode", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err


def test_a_teams_html_trace_and_gif(tmp_path, capsys):
    html, trace, gif = tmp_path / "t.html", tmp_path / "t.jsonl", tmp_path / "t.gif"
    argv = ["episode", "--humans", "2", "--robots", "3", "--n", "8", "--allocator", "fifo"]
    argv += ["--html", str(html), "--trace", str(trace), "--gif", str(gif), "--seed", "4"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert f"viewer: {html}" in out and "total reward" in out
    (trial,) = read_trace(trace)
    assert trial.header["version"] == 2
    assert (trial.header["config"]["humans"], trial.header["config"]["robots"]) == (2, 3)
    assert set(trial.steps[0]["actions"]) == {"robot_0", "robot_1", "robot_2", "human_0", "human_1"}
    assert '"taskstream-trace"' in html.read_text()
    with Image.open(gif) as image:
        assert image.n_frames == len(trial.steps) + 1
    again = tmp_path / "again.html"
    assert main(["episode", "--replay", str(trace), "--html", str(again), "--step", "5"]) == 0
    assert '"start":5' in again.read_text() and '"team":true' in again.read_text()


def test_a_teams_trial_in_the_terminal_is_one_line_a_step_and_where_everyone_is(capsys):
    argv = ["episode", "--humans", "2", "--robots", "2", "--n", "6", "--horizon", "5"]
    assert main(argv + ["--allocator", "greedy"]) == 0
    out = capsys.readouterr().out
    steps = [line for line in out.splitlines() if line.startswith("step ")]
    assert len(steps) == 5 and all("robot_1 " in s and "human_1 " in s for s in steps)
    assert out.count("  t=") == 6 and "total reward" in out


def test_a_pair_only_allocator_on_a_team_is_one_line(tmp_path, capsys):
    html = tmp_path / "x.html"
    argv = ["episode", "--humans", "2", "--compare", "heuristic", "oracle", "--html", str(html)]
    assert main(argv) == 2 and not html.exists()
    err = capsys.readouterr().err
    assert "allocator 'oracle'" in err and "play a team" in err and err.count("\n") == 1, err
