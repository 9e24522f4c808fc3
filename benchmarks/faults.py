"""Faults injected into the stores, each followed by the ordinary command: the table.

    python benchmarks/faults.py                       # every kind, 10 faults each
    python benchmarks/faults.py --faults 3 --kinds truncate,disk-full --seed 1

Every fault is made from outside the command (a kill -9, a file limit, a truncated
copy) or by a wrapper that starts the command with its store patched (a database
that may grow by a few pages, an I/O error at the k-th write); nothing in taskstream
knows it is tested. After each fault the ordinary command runs again (the same
`experiment run`; after a damaged file, `experiment recover` then `run` on the copy)
and its rows are compared with an uninterrupted run's. Per kind it prints: faults
tried, faults that landed (the command was running when killed, or it stopped on
the fault, or it refused the damaged file), runs that resumed to the same rows, rows
lost (stored before the fault and missing or changed after, plus an uninterrupted
run's rows missing at the end),
messages that were not one line (a traceback, or stderr lines that are not
taskstream's one-line errors and warnings), and damaged files written to.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import random
import re
import resource
import shutil
import signal
import sqlite3
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TIMING = {"wall_seconds", "decision_seconds", "finished_at", "host"}

#: Many quick trials (a run of a few seconds, most of it the store's commits).
QUICK = """\
[experiment]
name = "quick"
seed = 7
trials = 60

[[allocator]]
label = "Random"
name = "random"

[[allocator]]
label = "Heuristic"
name = "heuristic"

[[allocator]]
label = "Greedy"
name = "greedy"

[[scenario]]
name = "n3"
arrivals = "bernoulli"
n = 3
horizon = 30

[[scenario]]
name = "n5"
arrivals = "paper"
n = 5
horizon = 30
"""

#: A lookahead that learns its values first (each case with a cache of its own).
LEARNING = """\
[experiment]
name = "learning"
seed = 3
trials = 4

[[allocator]]
label = "Lookahead"
name = "lookahead"
options = { learn_rounds = 2, learn_states = 1500 }

[[scenario]]
name = "n3"
arrivals = "bernoulli"
n = 3
horizon = 12
"""

#: Started in place of `python -m taskstream.cli`, the store patched as argv[1] says.
WRAPPER = """\
import sqlite3, sys
from taskstream.experiments.store import ResultStore
kind, k = sys.argv[1], int(sys.argv[2])
if kind == "pages":
    create = ResultStore._create
    def _create(store):
        create(store)
        used = store.db.execute("PRAGMA page_count").fetchone()[0]
        store.db.execute(f"PRAGMA max_page_count = {used + k}")
    ResultStore._create = _create
else:
    add, calls = ResultStore.add, [0]
    def _add(store, row):
        calls[0] += 1
        if calls[0] == k:
            with store._faults():
                raise sqlite3.OperationalError("disk I/O error")
        return add(store, row)
    ResultStore.add = _add
from taskstream.cli import main
sys.exit(main(sys.argv[3:]))
"""

RAY_LOG = re.compile(r"^(\d{4}-\d\d-\d\d[ T]\d\d:\d\d:\d\d|\(raylet|\(pid=|\*\*\*|\[)")


def _env(cache: Path) -> dict:
    env = dict(os.environ, TASKSTREAM_CACHE=str(cache), PYTHONUNBUFFERED="1")
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    return env


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "taskstream.cli", *args]


def _run_args(file: Path, db: Path, jobs: int = 2, backend: str = "local") -> list[str]:
    return ["experiment", "run", str(file), "--results", str(db), "--jobs", str(jobs),
            "--backend", backend, "--quiet"]  # fmt: skip


def _rows(db: Path) -> dict:
    """key -> the row without its timing columns; {} when nothing can be read."""
    if not db.exists():
        return {}
    try:
        con = sqlite3.connect(f"{db.resolve().as_uri()}?mode=ro", uri=True)
        con.row_factory = sqlite3.Row
        rows = con.execute("SELECT * FROM trials").fetchall()
        con.close()
    except sqlite3.Error:
        return {}
    return {
        (r["scenario"], r["allocator"], r["trial"]): {
            k: v for k, v in dict(r).items() if k not in TIMING
        }
        for r in rows
    }


def _bad_message(stderr: str) -> bool:
    """A traceback, or lines that are neither taskstream's nor Ray's own log."""
    lines = [line for line in stderr.splitlines() if line.strip()]
    if "Traceback" in stderr:
        return True
    return any(not line.startswith("taskstream") and not RAY_LOG.match(line) for line in lines)


class Case:
    """One fault: the commands run, their messages, the rows before and after."""

    def __init__(self, work: Path) -> None:
        self.work = work
        self.cache = work / "cache"
        self.bad = 0

    def run(self, argv: list[str], *, timeout: float = 600, **kw) -> subprocess.CompletedProcess:
        done = subprocess.run(argv, env=_env(self.cache), cwd=self.work, capture_output=True,
                              text=True, timeout=timeout, **kw)  # fmt: skip
        self.bad += _bad_message(done.stderr)
        return done

    def start(self, argv: list[str], **kw) -> subprocess.Popen:
        return subprocess.Popen(argv, env=_env(self.cache), cwd=self.work, text=True,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, **kw)  # fmt: skip

    def finish(self, proc: subprocess.Popen) -> None:
        _, err = proc.communicate(timeout=600)
        self.bad += _bad_message(err)


def _has_rows(db: Path) -> bool:
    try:
        con = sqlite3.connect(f"{db.resolve().as_uri()}?mode=ro", uri=True)
    except sqlite3.Error:
        return False
    try:
        return con.execute("SELECT 1 FROM trials LIMIT 1").fetchone() is not None
    except sqlite3.Error:
        return False  # not made yet
    finally:
        con.close()


def _first_row(proc: subprocess.Popen, db: Path, timeout: float = 300) -> float:
    """When `db` first held a trial (or `proc` ended): the monotonic clock's time."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        if _has_rows(db):
            break
        time.sleep(0.02)
    return time.monotonic()


def _kill_after(proc: subprocess.Popen, delay: float, orphans: bool = False) -> bool:
    """kill -9 `proc` after `delay` s; whether it was still running. `orphans`: then
    also every process it had started (a local Ray's), which would outlive it."""
    deadline = time.monotonic() + delay
    while time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.01)
    if proc.poll() is not None:
        return False
    children = _descendants(proc.pid) if orphans else []
    proc.send_signal(signal.SIGKILL)
    for pid in children:
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)
    return True


def _descendants(pid: int) -> list[int]:
    found, todo = [], [pid]
    while todo:
        p = todo.pop()
        try:
            children = Path(f"/proc/{p}/task/{p}/children").read_text().split()
        except OSError:
            continue
        found += map(int, children)
        todo += map(int, children)
    return found


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def _kill_child(proc: subprocess.Popen, delay: float, marker: str) -> bool:
    """kill -9 a descendant of `proc` whose command line holds `marker`, after `delay` s."""
    deadline = time.monotonic() + delay + 60
    start = time.monotonic() + delay
    while time.monotonic() < deadline and proc.poll() is None:
        if time.monotonic() >= start:
            kids = [p for p in _descendants(proc.pid) if marker in _cmdline(p)]
            if kids:
                os.kill(random.choice(kids), signal.SIGKILL)
                return True
        time.sleep(0.02)
    return False


class Sweep:
    def __init__(self, work: Path, rng: random.Random) -> None:
        self.work, self.rng = work, rng
        self.files = {}
        for name, text in (("quick", QUICK), ("learning", LEARNING)):
            path = work / f"{name}.toml"
            path.write_text(text)
            self.files[name] = path
        self.reference, self.seconds = {}, {}

    def _case(self, kind: str, i: int) -> Case:
        folder = self.work / f"{kind}-{i}"
        folder.mkdir()
        return Case(folder)

    def ref(self, name: str, backend: str = "local") -> dict:
        """The rows of an uninterrupted run, timed on each backend asked for: until its
        first row is stored, and from then to its end."""
        if name + backend not in self.seconds:
            case = self._case(f"reference-{name}-{backend}", 0)
            jobs = 1 if name == "learning" else 2
            db = case.work / "r.sqlite"
            tic = time.monotonic()
            proc = case.start(_cli(*_run_args(self.files[name], db, jobs, backend)))
            first = _first_row(proc, db) - tic
            case.finish(proc)
            self.seconds[name + backend] = (first, time.monotonic() - tic - first)
            self.reference.setdefault(name, _rows(db))
        return self.reference[name]

    def _outcome(self, case: Case, db: Path, before: dict, name: str) -> tuple[bool, int]:
        after, reference = _rows(db), self.ref(name)
        lost = sum(after.get(k) != v for k, v in before.items())
        lost += sum(k not in after for k in reference)
        return after == reference, lost

    def kill(self, kind: str, i: int) -> tuple[bool, int, int, int]:
        """kill -9 of the run, of a pool worker, of a Ray worker, or during learning."""
        name = "learning" if kind == "kill-learning" else "quick"
        backend = "ray" if kind.startswith("kill-ray") else "local"
        self.ref(name, backend)
        case = self._case(kind, i)
        db = case.work / "r.sqlite"
        jobs = 1 if name == "learning" else 2
        proc = case.start(_cli(*_run_args(self.files[name], db, jobs, backend)))
        first, rest = self.seconds[name + backend]
        if name == "learning" or kind == "kill-worker":
            # anywhere in learning (before the first row) or after; a worker starting
            # (its trials already given to it) or running trials
            delay = self.rng.uniform(0.05, 1.0) * (first + rest)
        else:  # anywhere from the first row stored to the end
            delay = _first_row(proc, db) - time.monotonic() + self.rng.uniform(0, rest)
        if kind in ("kill-run", "kill-learning", "kill-ray-run"):
            landed = _kill_after(proc, delay, orphans=backend == "ray")
            proc.wait()
        else:
            marker = "ray::run_trial" if backend == "ray" else "spawn_main"
            landed = _kill_child(proc, delay, marker)
            case.finish(proc)
        before = _rows(db)
        case.run(_cli(*_run_args(self.files[name], db, jobs, backend)))
        same, lost = self._outcome(case, db, before, name)
        return landed, same, lost, case.bad, 0

    def disk(self, kind: str, i: int) -> tuple[bool, int, int, int]:
        """A database that may grow by a few pages, an I/O error at a write, or a file
        size limit (the kernel refuses to write past it)."""
        self.ref("quick")
        case = self._case(kind, i)
        db = case.work / "r.sqlite"
        argv = _run_args(self.files["quick"], db)
        if kind == "disk-full":
            pages = str(self.rng.randint(0, 60))
            done = case.run([sys.executable, "-c", WRAPPER, "pages", pages, *argv])
        elif kind == "io-error":
            k = self.rng.randint(1, len(self.ref("quick")))
            done = case.run([sys.executable, "-c", WRAPPER, "write", str(k), *argv])
        else:
            limit = self.rng.randint(4096, 400_000)

            def cap() -> None:
                resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

            done = case.run(_cli(*argv), preexec_fn=cap)
        before = _rows(db)
        case.run(_cli(*argv))
        same, lost = self._outcome(case, db, before, "quick")
        return done.returncode != 0, same, lost, case.bad, 0

    def truncate(self, kind: str, i: int) -> tuple[bool, int, int, int]:
        """A finished results file cut at a random length, then run, recover, run."""
        self.ref("quick")
        case = self._case(kind, i)
        whole = self.work / "reference-quick-local-0" / "r.sqlite"
        db = case.work / "r.sqlite"
        data = whole.read_bytes()
        db.write_bytes(data[: self.rng.randrange(0, len(data))])
        before_bytes = db.read_bytes()
        done = case.run(_cli(*_run_args(self.files["quick"], db)))
        refused = done.returncode == 2
        written = int(refused and db.read_bytes() != before_bytes)
        final = db
        if refused:
            copy = case.work / "recovered.sqlite"
            if case.run(_cli("experiment", "recover", str(db), "--out", str(copy))).returncode:
                copy = case.work / "fresh.sqlite"  # nothing could be read: start anew
            case.run(_cli(*_run_args(self.files["quick"], copy)))
            final = copy
        same, lost = self._outcome(case, final, {}, "quick")
        return refused, same, lost, case.bad, written

    def bound(self, kind: str, i: int) -> tuple[bool, int, int, int]:
        """kill -9 of a checkpointed clairvoyant bound, then the same command."""
        argv = _cli("optimal", "--bound-only", "--n", "6", "--json")
        if "bound" not in self.reference:
            case = self._case("reference-bound", 0)
            tic = time.monotonic()
            self.reference["bound"] = json.loads(case.run(argv).stdout)["bound"]
            self.seconds["bound"] = time.monotonic() - tic
        case = self._case(kind, i)
        folder = case.work / "stages"
        proc = case.start([*argv, "--checkpoint", str(folder)])
        landed = _kill_after(proc, self.rng.uniform(0.05, 1.0) * self.seconds["bound"])
        proc.wait()
        done = case.run([*argv, "--checkpoint", str(folder)])
        try:
            got = json.loads(done.stdout)["bound"]
        except (ValueError, KeyError):
            got = {}
        keys = ("total_reward", "packed", "largest_stage")
        same = all(got.get(k) == self.reference["bound"][k] for k in keys)
        return landed, same, int(not same), case.bad, 0


KINDS = {
    "kill-run": Sweep.kill,
    "kill-worker": Sweep.kill,
    "kill-ray-run": Sweep.kill,
    "kill-ray-worker": Sweep.kill,
    "kill-learning": Sweep.kill,
    "kill-bound": Sweep.bound,
    "disk-full": Sweep.disk,
    "io-error": Sweep.disk,
    "file-limit": Sweep.disk,
    "truncate": Sweep.truncate,
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--faults", type=int, default=10, help="faults of each kind")
    parser.add_argument("--ray-faults", type=int, default=3, help="of each Ray kind (slow)")
    parser.add_argument("--kinds", default=",".join(KINDS), help="comma-separated")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--keep", action="store_true", help="keep the work folder")
    args = parser.parse_args()
    kinds = args.kinds.split(",")
    work = Path(tempfile.mkdtemp(prefix="taskstream-faults-"))
    sweep = Sweep(work, random.Random(args.seed))
    header = (f"{'fault':<16}{'tried':>7}{'landed':>8}{'resumed':>9}{'rows lost':>11}"
              f"{'not one line':>14}{'damaged written':>17}")  # fmt: skip
    lines = []
    try:
        for kind in kinds:
            if kind.startswith("kill-ray"):
                try:
                    import ray  # noqa: F401
                except ImportError:
                    print(f"{kind}: skipped (Ray is not installed)")
                    continue
            count = args.ray_faults if kind.startswith("kill-ray") else args.faults
            tally = [0, 0, 0, 0, 0]
            tic = time.monotonic()
            for i in range(count):
                outcome = KINDS[kind](sweep, kind, i)
                tally = [a + int(b) for a, b in zip(tally, outcome, strict=True)]
            lines.append(f"{kind:<16}{count:>7}{tally[0]:>8}{tally[1]:>9}{tally[2]:>11}"
                         f"{tally[3]:>14}{tally[4]:>17}")  # fmt: skip
            print(f"{lines[-1]}   ({time.monotonic() - tic:.0f} s)", flush=True)
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)
    print()
    print(header)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
