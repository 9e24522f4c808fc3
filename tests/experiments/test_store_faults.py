"""Faults of the results file: each is one line and exit 2, and nothing stored is lost.

Damaged and foreign files are refused untouched, a full disk or an I/O error keeps the
trials stored before it, a locked file and a folder that cannot be made are named, and
two runs on one file each run and store their own trials. The randomized sweep of the
same faults, with kills, is `benchmarks/faults.py` (docs/experiments.md).
"""

from __future__ import annotations

import hashlib
import os
import random
import re
import sqlite3
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from exp_helpers import SMALL, comparable

from taskstream.cli import main
from taskstream.experiments import ResultStore, StoreError, parse, run_experiment
from taskstream.experiments import store as store_module
from taskstream.experiments.salvage import salvage

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]


@pytest.fixture(scope="module")
def clean(tmp_path_factory) -> Path:
    """The small experiment, run without a fault."""
    db = tmp_path_factory.mktemp("clean") / "clean.sqlite"
    run_experiment(parse(SMALL), db, jobs=1, progress=False)
    return db


def _rows(db: Path) -> list[dict]:
    with ResultStore(db, readonly=True) as store:
        return comparable(store.rows())


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _one_line(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert err.startswith("taskstream experiment: error: ") and "\n" not in err, err
    assert "Traceback" not in err
    return err


def _run(small_file: Path, db: Path) -> int:
    return main(["experiment", "run", str(small_file), "--results", str(db), "--jobs", "1",
                 "--quiet"])  # fmt: skip


@pytest.mark.parametrize("command", ["run", "report", "export"])
def test_a_file_that_is_not_a_database_is_refused_untouched(small_file, tmp_path, capsys, command):
    db = tmp_path / "notes.sqlite"
    db.write_bytes(b"these are my notes, not a database\n" * 50)
    before = _digest(db)
    argv = {
        "run": ["run", str(small_file), "--results", str(db), "--quiet"],
        "report": ["report", str(db)],
        "export": ["export", str(db)],
    }[command]
    assert main(["experiment", *argv]) == 2
    err = _one_line(capsys)
    assert str(db) in err and "not a database" in err and "--results" in err
    assert _digest(db) == before
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith("notes")] == ["notes.sqlite"]


def test_a_database_of_another_program_is_refused_untouched(small_file, tmp_path, capsys):
    db = tmp_path / "other.sqlite"
    with sqlite3.connect(db) as con:
        con.execute("CREATE TABLE invoices (id INTEGER)")
    before = _digest(db)
    assert _run(small_file, db) == 2
    assert "not a taskstream results file (its tables: invoices)" in _one_line(capsys)
    assert _digest(db) == before


def test_a_truncated_file_is_refused_and_recovered_to_the_same_rows(
    small_file, clean, tmp_path, capsys
):
    size = clean.stat().st_size
    cuts = random.Random(25).sample(range(100, size), 3)
    for cut in cuts:
        db = tmp_path / f"cut{cut}.sqlite"
        db.write_bytes(clean.read_bytes()[:cut])
        before = _digest(db)
        assert _run(small_file, db) == 2, cut
        err = _one_line(capsys)
        assert str(db) in err and f"taskstream experiment recover {db}" in err
        assert _digest(db) == before  # never repaired, never written

        assert main(["experiment", "recover", str(db)]) == 0
        copy = tmp_path / f"cut{cut}-recovered.sqlite"
        assert f"into {copy}" in capsys.readouterr().out
        assert _run(small_file, copy) == 0
        assert _rows(copy) == _rows(clean), cut


def test_salvage_keeps_what_a_damaged_page_spares(clean, tmp_path):
    db = tmp_path / "holed.sqlite"
    data = bytearray(clean.read_bytes())
    page = 4096
    at = data.rfind(b'{"rest_threshold": 2.5}') // page  # a page of trial rows, not an index
    data[at * page : (at + 1) * page] = bytes(page)
    db.write_bytes(bytes(data))
    with pytest.raises(StoreError, match="damaged"):
        ResultStore(db)
    copied = salvage(db, tmp_path / "copy.sqlite")
    kept = _rows(tmp_path / "copy.sqlite")
    assert 0 < copied.trials == len(kept) < len(_rows(clean))
    assert copied.unreadable == len(_rows(clean)) - len(kept)
    assert all(row in _rows(clean) for row in kept)
    with pytest.raises(StoreError, match="exists"):
        salvage(db, tmp_path / "copy.sqlite")


def _full(pages: int):
    """A store's `_create` that lets it grow by `pages` pages: a disk that fills mid-run."""
    create = ResultStore._create

    def _create(store) -> None:
        create(store)
        used = store.db.execute("PRAGMA page_count").fetchone()[0]
        store.db.execute(f"PRAGMA max_page_count = {used + pages}")

    return _create


@pytest.mark.parametrize("pages", [0, 1])
def test_a_full_disk_keeps_the_trials_before_and_resumes(
    small_file, clean, tmp_path, capsys, monkeypatch, pages
):
    db = tmp_path / "full.sqlite"
    with monkeypatch.context() as patch:
        patch.setattr(ResultStore, "_create", _full(pages))
        assert _run(small_file, db) == 2
    err = _one_line(capsys)
    assert f"{db}: the disk is full" in err and "run the same command again" in err
    stored = int(err.split("after this run stored ")[1].split()[0])
    kept = _rows(db)
    assert len(kept) == stored < len(_rows(clean))
    assert all(row in _rows(clean) for row in kept)
    assert _run(small_file, db) == 0
    assert f"{len(_rows(clean)) - stored} trials run, {stored} already stored" in (
        capsys.readouterr().out
    )
    assert _rows(db) == _rows(clean)


def test_an_io_error_at_a_write_keeps_the_trials_before(
    small_file, clean, tmp_path, capsys, monkeypatch
):
    db = tmp_path / "io.sqlite"
    add, calls = ResultStore.add, []

    def failing_add(store, row):
        calls.append(row)
        if len(calls) == 6:
            with store._faults():
                raise sqlite3.OperationalError("disk I/O error")
        return add(store, row)

    with monkeypatch.context() as patch:
        patch.setattr(ResultStore, "add", failing_add)
        assert _run(small_file, db) == 2
    err = _one_line(capsys)
    assert "writing failed (disk I/O error), after this run stored 5 trials" in err
    assert len(_rows(db)) == 5
    assert _run(small_file, db) == 0
    assert _rows(db) == _rows(clean)


def test_a_locked_file_is_named_and_its_report_still_reads(
    small_file, clean, tmp_path, capsys, monkeypatch
):
    db = tmp_path / "locked.sqlite"
    db.write_bytes(clean.read_bytes())
    monkeypatch.setattr(store_module, "LOCK_SECONDS", 0.2)
    holder = sqlite3.connect(db, isolation_level=None)
    holder.execute("BEGIN EXCLUSIVE")
    try:
        assert _run(small_file, db) == 2
        err = _one_line(capsys)
        assert f"{db} is locked by another process" in err and "wait for it" in err
        out = tmp_path / "out.csv"
        assert main(["experiment", "export", str(db), "--out", str(out)]) == 0
    finally:
        holder.close()
    assert out.read_text().count("\n") == 1 + len(_rows(clean))


def test_a_folder_that_cannot_be_made_and_an_export_nowhere(small_file, clean, tmp_path, capsys):
    wall = tmp_path / "a-file"
    wall.write_text("")
    assert _run(small_file, wall / "results.sqlite") == 2
    err = _one_line(capsys)
    assert str(wall) in err and "use another --results path" in err
    out = tmp_path / "missing" / "rows.csv"
    assert main(["experiment", "export", str(clean), "--out", str(out)]) == 2
    err = _one_line(capsys)
    assert str(out) in err and "make the folder first" in err and "--out" in err
    assert not out.parent.exists()


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes through read-only permissions")
def test_a_read_only_file_is_named(small_file, clean, tmp_path, capsys):
    db = tmp_path / "ro.sqlite"
    db.write_bytes(clean.read_bytes())
    db.chmod(0o444)
    try:
        assert _run(small_file, db) == 2
        assert "cannot be written" in _one_line(capsys)
        assert main(["experiment", "report", str(db), "--no-viewers",
                     "--out", str(tmp_path / "rep")]) == 0  # fmt: skip
    finally:
        db.chmod(0o644)


#: Eight trials of about a second each: long enough for a second run to join.
SLOW = textwrap.dedent(
    """\
    [experiment]
    name = "shared"
    seed = 5
    trials = 4

    [[allocator]]
    label = "Slow A"
    name = "exp_helpers:SlowHeuristic"
    options = { delay = 0.2 }

    [[allocator]]
    label = "Slow B"
    name = "exp_helpers:SlowHeuristic"
    options = { delay = 0.25 }

    [[scenario]]
    name = "s"
    arrivals = "bernoulli"
    n = 3
    horizon = 5
    """
)


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), str(HERE), env.get("PYTHONPATH", "")])
    return env


def test_two_runs_on_one_file_run_each_trial_once(tmp_path):
    file = tmp_path / "slow.toml"
    file.write_text(SLOW)
    db = tmp_path / "shared.sqlite"
    command = [sys.executable, "-m", "taskstream.cli", "experiment", "run", str(file),
               "--results", str(db), "--jobs", "1", "--quiet"]  # fmt: skip
    first = subprocess.Popen(command, env=_env(), cwd=tmp_path, stdout=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and first.poll() is None:
        if db.exists() and _count(db) >= 1:
            break
        time.sleep(0.05)
    second = subprocess.run(command, env=_env(), cwd=tmp_path, capture_output=True, text=True,
                            timeout=300)  # fmt: skip
    out_first, _ = first.communicate(timeout=300)
    assert first.returncode == 0 and second.returncode == 0, second.stderr
    planned = parse(SLOW, build=False).n_trials
    ran = [int(re.search(r"(\d+) trials run,", out)[1]) for out in (out_first, second.stdout)]
    assert sum(ran) == planned and ran[1] > 0, (out_first, second.stdout)
    assert "another run (pid " in second.stdout and "this run ran and stored" in second.stdout
    rows = _rows(db)
    assert len({(r["scenario"], r["allocator"], r["trial"]) for r in rows}) == len(rows) == planned
    # the same trials without the waits: the same rows but for the options naming them
    clean = tmp_path / "clean.sqlite"
    run_experiment(parse(re.sub(r"delay = [0-9.]+", "delay = 0.0", SLOW)), clean, jobs=1,
                   progress=False)  # fmt: skip
    assert [r.pop("allocator_options") for r in rows] == 4 * ['{"delay": 0.2}'] + 4 * [
        '{"delay": 0.25}'
    ]
    assert rows == [{k: v for k, v in r.items() if k != "allocator_options"} for r in _rows(clean)]


def _count(db: Path) -> int:
    try:
        with sqlite3.connect(db, timeout=5) as con:
            return con.execute("SELECT COUNT(*) FROM trials").fetchone()[0]
    except sqlite3.Error:
        return 0


def _workers(pid: int) -> list[int]:
    try:
        children = Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
    except OSError:
        return []
    return [int(c) for c in children if b"spawn_main" in Path(f"/proc/{c}/cmdline").read_bytes()]


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="finds the workers in /proc")
def test_a_killed_worker_stops_the_run_in_one_line_and_it_resumes(small_file, clean, tmp_path):
    db = tmp_path / "r.sqlite"
    command = [sys.executable, "-m", "taskstream.cli", "experiment", "run", str(small_file),
               "--results", str(db), "--jobs", "2", "--quiet"]  # fmt: skip
    run = subprocess.Popen(command, env=_env(), cwd=tmp_path, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and run.poll() is None:
        workers = _workers(run.pid)
        if workers:  # still starting, or running its first trials
            os.kill(workers[0], 9)
            break
        time.sleep(0.02)
    # Bounded, with room for a loaded machine: the tests run on every core, and the
    # surviving worker may be loading the compiled code when the other is killed.
    _, err = run.communicate(timeout=300)
    assert run.returncode == 2, err
    err = err.strip()
    assert "\n" not in err and "a worker process ended abruptly" in err
    assert "run the same command again to resume" in err
    done = subprocess.run(command, env=_env(), cwd=tmp_path, capture_output=True, text=True,
                          timeout=300)  # fmt: skip
    assert done.returncode == 0 and not done.stderr
    assert _rows(db) == _rows(clean)
