"""How far exact dynamic programming goes: reachable states, seconds and peak memory by n.

    python benchmarks/optimal_scaling.py --n 1 2 3 4 5 6 7 --horizon 30 [--threads 2]

Each n runs in a fresh process (so peak memory is its own) and solves the paper's
sequence beside Bernoulli arrivals, as `taskstream optimal` does. Prints a Markdown table.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

CHILD = """
import json, resource, sys, time
import numba
from taskstream.conveyor import ConveyorConfig
from taskstream.exact import default_sequence, estimated_bytes, estimated_table_states, solve
config = ConveyorConfig(n=int(sys.argv[1]), horizon=int(sys.argv[2]))
threads = int(sys.argv[3])
numba.set_num_threads(threads)
solve(ConveyorConfig(n=1, horizon=2), (1, 1), parallel=threads > 1)  # compile outside the timing
tic, cpu = time.perf_counter(), time.process_time()
sol = solve(config, default_sequence(config), max_bytes=2**62, parallel=threads > 1)
print(json.dumps({
    "n": config.n, "horizon": config.horizon, "reachable": sol.reachable_states,
    "largest_stage": max(len(b) for b in sol.stages),
    "table": estimated_table_states(config), "seconds": time.perf_counter() - tic,
    "cpu": time.process_time() - cpu, "bound_mb": estimated_bytes(config) / 2**20,
    "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    "v_star": sol.values["bernoulli"]["optimal"][0],
}))
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    parser.add_argument("--horizon", type=int, default=30)
    parser.add_argument(
        "--threads", type=int, default=1, help="numba threads for the backward pass (default 1)"
    )
    args = parser.parse_args()
    print(
        "| n | horizon | reachable (state, stage) pairs | largest stage | value table | "
        "seconds | CPU seconds | peak memory (MiB) | estimated_bytes (MiB) | V* |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for n in args.n:
        out = subprocess.run(
            [sys.executable, "-c", CHILD, str(n), str(args.horizon), str(args.threads)],
            check=True,
            capture_output=True,
            text=True,
        ).stdout
        r = json.loads(out.strip().splitlines()[-1])
        print(
            f"| {r['n']} | {r['horizon']} | {r['reachable']:,} | {r['largest_stage']:,} | "
            f"{r['table']:,} | {r['seconds']:.1f} | {r['cpu']:.1f} | {r['peak_mb']:.0f} | "
            f"{r['bound_mb']:.0f} | {r['v_star']:.4f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
