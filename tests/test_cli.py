"""The command line as a user runs it: help, a tiny episode, and one-line errors naming the
flag, exit code 2."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from taskstream import ConveyorConfig, ConveyorModel, make_allocator, run_episode
from taskstream.cli import main

ROOT = Path(__file__).resolve().parents[1]


def run_main(argv, capsys):
    """(exit code, stdout, stderr) of `taskstream ARGV` run in this process."""
    try:
        code = main(argv)
    except SystemExit as exit_:
        code = exit_.code
    out, err = capsys.readouterr()
    return code, out, err


def test_help_lists_the_commands(capsys):
    code, out, _ = run_main(["--help"], capsys)
    assert code == 0
    assert "usage: taskstream" in out and "episode" in out


def test_episode_help_lists_scenario_and_allocator_flags(capsys):
    code, out, _ = run_main(["episode", "--help"], capsys)
    assert code == 0
    for flag in ("--n", "--lr-bias", "--p-arrival", "--horizon", "--arrivals", "--seed"):
        assert flag in out
    assert "--rest-threshold" in out  # the default allocator, heuristic, has this option
    code, out, _ = run_main(["episode", "--allocator", "random", "--help"], capsys)
    assert code == 0 and "--rest-threshold" not in out


def expected_total(n, horizon, allocator="heuristic", seed=0, **options):
    model = ConveyorModel(ConveyorConfig(n=n, horizon=horizon))
    return run_episode(
        model, make_allocator(allocator, model, seed=seed, **options), "paper", seed=seed
    )


def check_episode_output(out: str, n: int, horizon: int, record):
    steps = re.findall(r"^step (\d+): robot (\S+), human (\S+)", out, flags=re.M)
    assert [int(k) for k, _, _ in steps] == list(range(1, horizon + 1))
    names = ConveyorModel(ConveyorConfig(n=n)).action_names
    assert all(ra in names and ha in names for _, ra, ha in steps)
    assert out.count("belt ") == horizon + 1  # the start and every step drawn
    last = out.strip().splitlines()[-1]
    assert last.startswith(f"total reward {record.total_reward:.2f}, packed {record.packed}")
    assert f"arrived {record.arrived}" in last


def test_episode_in_process(capsys):
    code, out, err = run_main(["episode", "--n", "3", "--horizon", "3"], capsys)
    assert code == 0 and err == ""
    check_episode_output(out, 3, 3, expected_total(3, 3))


def test_episode_with_options_in_process(capsys):
    argv = ["episode", "--n", "5", "--horizon", "6", "--seed", "4", "--rest-threshold", "1.5"]
    code, out, _ = run_main(argv, capsys)
    assert code == 0
    check_episode_output(out, 5, 6, expected_total(5, 6, seed=4, rest_threshold=1.5))
    assert re.search(r"^step \d+: robot \S+, human rest ", out, flags=re.M)  # tired at 1.5


def test_episode_as_a_subprocess():
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    done = subprocess.run(
        [sys.executable, "-m", "taskstream.cli", "episode", "--n", "3", "--horizon", "3"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env=env,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    check_episode_output(done.stdout, 3, 3, expected_total(3, 3))


@pytest.mark.parametrize(
    ("argv", "flag"),
    [
        (["episode", "--n", "0"], "--n"),
        (["episode", "--n", "x"], "--n"),
        (["episode", "--lr-bias", "7"], "--lr-bias"),
        (["episode", "--p-arrival", "1.5"], "--p-arrival"),
        (["episode", "--horizon", "-1"], "--horizon"),
        (["episode", "--robot-accuracy", "lots"], "--robot-accuracy"),
        (["episode", "--failure-divisor", "2"], "--failure-divisor"),
        (["episode", "--seed", "one"], "--seed"),
        (["episode", "--bogus"], "--bogus"),
        (["episode", "--allocator", "nope"], "nope"),
        (["episode", "--rest-threshold", "high"], "--rest-threshold"),
        (["episode", "--arrivals", "12"], "arrivals"),
        (["episode", "--horizon", "31"], "arrivals"),  # the paper's sequence has 30 steps
        (["fly"], "fly"),
    ],
)
def test_bad_flags_end_in_one_line_naming_the_flag(argv, flag, capsys):
    code, out, err = run_main(argv, capsys)
    assert code == 2
    assert "Traceback" not in err
    assert err.count("\n") == 1, err  # one line, no usage block
    last = err.strip().splitlines()[-1]
    assert re.match(r"^taskstream( \w+)?: error: ", last), err
    assert flag in last
    assert "allowed" in last or "invalid choice" in last or "unrecognized" in last


def test_scenario_errors_are_a_single_line(capsys):
    """Mistakes found after parsing (values out of range) print exactly one line."""
    code, _, err = run_main(["episode", "--n", "3", "--lr-bias", "3"], capsys)
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("taskstream episode: error: --lr-bias")
