"""The results store: one row per trial, never twice, and resumption after a kill."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from exp_helpers import SMALL, comparable

from taskstream.experiments import ResultsMismatchError, ResultStore, parse, plan, run_experiment
from taskstream.experiments.runner import pending, run_trial
from taskstream.experiments.store import COLUMNS

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]


def test_a_row_holds_every_column_and_is_stored_once(tmp_path):
    task = plan(parse(SMALL))[0]
    row = run_trial(task)
    assert set(row) == set(COLUMNS)
    assert row["rests"] == row["human_rests"] + row["robot_rests"]
    assert row["seed"] == task.seed and row["version"]
    with ResultStore(tmp_path / "r.sqlite") as store:
        assert store.add(row) is True
        assert store.add(row) is False
        assert store.count() == 1
        (stored,) = store.rows()
    assert comparable([stored]) == comparable([row])


def test_resume_skips_finished_trials_and_refuses_changed_settings(tmp_path):
    spec = parse(SMALL)
    db = tmp_path / "r.sqlite"
    with ResultStore(db) as store:
        for task in plan(spec)[:4]:
            store.add(run_trial(task))
        assert len(pending(spec, store)) == spec.n_trials - 4
    summary = run_experiment(spec, db, jobs=1, progress=False)
    assert (summary.skipped, summary.finished, summary.failed) == (4, spec.n_trials - 4, ())
    changed = parse(SMALL.replace("rest_threshold = 2.5", "rest_threshold = 2.0"))
    with pytest.raises(ResultsMismatchError, match="allocator_options"):
        run_experiment(changed, db, jobs=1, progress=False)
    reseeded = parse(SMALL.replace("seed = 11", "seed = 12"))
    with pytest.raises(ResultsMismatchError, match="seed"):
        run_experiment(reseeded, db, jobs=1, progress=False)


SLOW = textwrap.dedent(
    """\
    [experiment]
    name = "slow"
    seed = 3
    trials = 4

    [[allocator]]
    label = "Slow heuristic"
    name = "exp_helpers:SlowHeuristic"
    options = { delay = 0.06 }

    [[allocator]]
    label = "Random"
    name = "random"

    [[scenario]]
    name = "s"
    arrivals = "bernoulli"
    n = 5
    horizon = 5
    """
)


def _count(db: Path) -> int:
    if not db.exists():
        return 0
    try:
        with sqlite3.connect(db, timeout=5) as con:
            return con.execute("SELECT COUNT(*) FROM trials").fetchone()[0]
    except sqlite3.OperationalError:  # not made yet
        return 0


def _command(file: Path, db: Path, jobs: int) -> list[str]:
    return [sys.executable, "-m", "taskstream.cli", "experiment", "run", str(file),
            "--results", str(db), "--jobs", str(jobs), "--quiet"]  # fmt: skip


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), str(HERE), env.get("PYTHONPATH", "")])
    return env


def test_a_killed_run_resumes_without_loss_or_duplicates(tmp_path):
    file = tmp_path / "slow.toml"
    file.write_text(SLOW)
    planned = parse(SLOW, build=False).n_trials
    db = tmp_path / "killed.sqlite"
    run = subprocess.Popen(_command(file, db, 2), env=_env(), cwd=tmp_path)
    deadline = time.monotonic() + 120
    while _count(db) < 2 and run.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    run.send_signal(signal.SIGKILL)
    run.wait()
    at_kill = _count(db)
    assert 2 <= at_kill < planned, "the run must be killed mid-way"

    subprocess.run(_command(file, db, 2), env=_env(), cwd=tmp_path, check=True)
    clean = tmp_path / "clean.sqlite"
    run_experiment(parse(SLOW), clean, jobs=1, progress=False)

    with ResultStore(db) as resumed, ResultStore(clean) as reference:
        rows = resumed.rows()
        keys = [(r["scenario"], r["allocator"], r["trial"]) for r in rows]
        assert len(keys) == len(set(keys)) == planned
        assert comparable(rows) == comparable(reference.rows())
