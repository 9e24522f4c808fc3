"""The exact solver of this tree against another's, side by side: seconds of one solve.

    git worktree add --detach /tmp/old-tree COMMIT
    python benchmarks/exact_loop.py --old /tmp/old-tree [--repeats 3] [--cases solve:5 bound:7]

Cases: `solve` as `taskstream optimal` runs it (the paper's sequence beside Bernoulli
arrivals) at n = 5, 6, and `clairvoyant_bound` on the paper's arrivals at n = 5, 7.
Two versions of one package do not share a process, so every timed solve runs in a
fresh subprocess with its tree first on the path, after a small warm-up solve there
(numba's cache is each tree's own); the trees alternate, so that a shared machine's
drift falls on both. Prints each run, then per case the median wall and CPU seconds and
the ratio new / old, and whether the two trees' values are equal to the last bit.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

CHILD = """
import json, sys, time
tree, case, n, threads = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
sys.path.insert(0, tree)
import numba
import taskstream
assert taskstream.__file__.startswith(tree), taskstream.__file__
from taskstream.conveyor import ConveyorConfig
from taskstream.exact import default_sequence, solve
from taskstream.exact.clairvoyant import clairvoyant_bound
numba.set_num_threads(threads)
parallel = threads > 1

def run(config):
    if case == "solve":
        sol = solve(config, default_sequence(config), max_bytes=2**62, parallel=parallel)
        return sol.values["bernoulli"]["optimal"][0], sol.values["fixed"]["clairvoyant"][0]
    bound = clairvoyant_bound(config, "paper", parallel=parallel)
    return bound.total_reward, bound.packed

run(ConveyorConfig(n=2, horizon=4))  # compile (or load the cache) outside the timing
tic, cpu = time.perf_counter(), time.process_time()
values = run(ConveyorConfig(n=n, horizon=30))
print(json.dumps({"seconds": time.perf_counter() - tic, "cpu": time.process_time() - cpu,
                  "values": [v.hex() for v in values]}))
"""

CASES = (("solve", 5), ("solve", 6), ("bound", 5), ("bound", 7))


def _time(tree: Path, case: str, n: int, threads: int) -> dict:
    out = subprocess.run(
        [sys.executable, "-c", CHILD, str(tree), case, str(n), str(threads)],
        check=True,
        capture_output=True,
        text=True,
        cwd=tree,
    ).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", type=Path, required=True, help="the tree to compare with")
    parser.add_argument("--new", type=Path, default=Path(__file__).resolve().parents[1])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1, help="numba threads (default 1)")
    parser.add_argument(
        "--cases",
        nargs="+",
        default=[f"{case}:{n}" for case, n in CASES],
        help="CASE:N of solve or bound (default: " + " ".join(f"{c}:{n}" for c, n in CASES) + ")",
    )
    args = parser.parse_args()
    cases = [(c.split(":")[0], int(c.split(":")[1])) for c in args.cases]
    trees = {"old": args.old.resolve(), "new": args.new.resolve()}
    runs = {(case, n, which): [] for case, n in cases for which in trees}
    for case, n in cases:
        for r in range(args.repeats):
            for which, tree in trees.items():
                result = _time(tree, case, n, args.threads)
                runs[case, n, which].append(result)
                print(
                    f"{case} n={n} run {r + 1} {which}: {result['seconds']:.2f} s "
                    f"({result['cpu']:.2f} CPU s)",
                    flush=True,
                )
    print("\n| case | n | old s (CPU) | new s (CPU) | new / old (CPU) | values equal |")
    print("|---|---|---|---|---|---|")
    for case, n in cases:
        old, new = runs[case, n, "old"], runs[case, n, "new"]
        wall = [statistics.median(r["seconds"] for r in x) for x in (old, new)]
        cpu = [statistics.median(r["cpu"] for r in x) for x in (old, new)]
        same = all(r["values"] == old[0]["values"] for r in old + new)
        print(
            f"| {case} | {n} | {wall[0]:.2f} ({cpu[0]:.2f}) | {wall[1]:.2f} ({cpu[1]:.2f}) | "
            f"{wall[1] / wall[0]:.3f} ({cpu[1] / cpu[0]:.3f}) | {same} |"
        )


if __name__ == "__main__":
    main()
