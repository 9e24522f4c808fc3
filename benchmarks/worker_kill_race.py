"""A pool worker killed at a random moment early in a run, again and again: the run must
stop in one line each time, never hang (docs/experiments.md, "Faults").

    python benchmarks/worker_kill_race.py [--rounds 15] [--tree .]

Each round starts `taskstream experiment run` on a small file with two workers, kills
the first worker 0 to 0.5 s after it appears, and waits 60 s for the run to stop. It
prints each round and the number of runs that hung. Load the machine (every core busy)
to widen the race: before the runner killed a broken pool's surviving workers, 3 rounds
of 15 hung under load (Python 3.11.7); after, none.
"""

from __future__ import annotations

import argparse
import os
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "experiments"))
from exp_helpers import SMALL  # noqa: E402


def _workers(pid: int) -> list[int]:
    try:
        children = Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
    except OSError:
        return []
    found = []
    for child in children:
        try:
            if b"spawn_main" in Path(f"/proc/{child}/cmdline").read_bytes():
                found.append(int(child))
        except OSError:
            pass
    return found


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=15)
    parser.add_argument("--tree", type=Path, default=ROOT, help="the taskstream tree to run")
    args = parser.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="kill-race-"))
    (folder / "small.toml").write_text(SMALL)
    env = dict(os.environ, PYTHONPATH=str(args.tree.resolve()))
    rng = random.Random(0)
    hangs = 0
    for r in range(args.rounds):
        command = [sys.executable, "-m", "taskstream.cli", "experiment", "run",
                   str(folder / "small.toml"), "--results", str(folder / f"r{r}.sqlite"),
                   "--jobs", "2", "--quiet"]  # fmt: skip
        run = subprocess.Popen(command, env=env, cwd=folder, stderr=subprocess.PIPE, text=True)
        delay, start, killed = rng.uniform(0.0, 0.5), time.monotonic(), False
        while time.monotonic() - start < 60 and run.poll() is None:
            workers = _workers(run.pid)
            if workers and time.monotonic() - start > delay:
                os.kill(workers[0], 9)
                killed = True
                break
            time.sleep(0.005)
        try:
            run.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            hangs += 1
            for child in _workers(run.pid):
                os.kill(child, 9)
            run.kill()
            run.communicate()
        print(f"round {r}: killed {killed}, exit {run.returncode}, hung so far {hangs}")
    print(f"hung: {hangs} of {args.rounds}")


if __name__ == "__main__":
    main()
