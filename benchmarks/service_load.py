"""Load on the service over the loopback address: cells deciding at a deadline, at once.

    python benchmarks/service_load.py                       # 8 cells, 0.05 s, 60 s
    python benchmarks/service_load.py --cells 4 --seconds 10 --allocator joint \\
        --options '{"time_limit": 0.04}'
    python benchmarks/service_load.py --url http://127.0.0.1:8000   # a running service

Starts `taskstream serve` on 127.0.0.1 (a free port, a store in a temporary folder)
unless --url names one on this machine, makes one session a cell, and runs each cell on
its own thread: a trial step by step (the state it gets back from its own simulated
belt), a decision every step with `deadline_ms`, for a fixed time and at most a fixed
count of decisions, then stops. Prints the decisions answered and their rate, the time
past the deadline at the 50th and 99th percentiles and the maximum (as the service
timed it, and as the cell saw it, loopback round trip included), the fallbacks, the
errors, and the sessions still answering at the end. Figures, never assertions.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx
import numpy as np

import taskstream as ts
from taskstream.conveyor import kernel
from taskstream.service import Client, ServiceError

ROOT = Path(__file__).resolve().parents[1]


def start_service(store: Path) -> tuple[subprocess.Popen, str]:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
    }
    process = subprocess.Popen(
        [sys.executable, "-m", "taskstream.cli", "serve", "--host", "127.0.0.1",
         "--port", str(port), "--store", str(store), "--max-sessions", "1000"],
        env=env, stdout=subprocess.DEVNULL,
    )  # fmt: skip
    url = f"http://127.0.0.1:{port}"
    end = time.monotonic() + 300
    while time.monotonic() < end:
        try:
            httpx.get(f"{url}/sessions", timeout=1.0)
            return process, url
        except httpx.TransportError:
            time.sleep(0.2)
    process.kill()
    raise SystemExit("the service did not start")


def cell(url, session_id, config, deadline_ms, stop_at, limit, out, seed) -> None:
    """One cell's loop: decide, step its own belt, until the time or the count is up."""
    model = ts.ConveyorModel(config)
    rng = np.random.default_rng(seed)
    with Client(url) as client:
        while time.perf_counter() < stop_at and len(out["server"]) < limit:
            state = model.initial_state()
            row = model.encode(state)
            nxt = np.empty_like(row)
            for _ in range(config.horizon):
                if time.perf_counter() >= stop_at or len(out["server"]) >= limit:
                    return
                tic = time.perf_counter()
                try:
                    answer = client.decide(session_id, state, deadline_ms=deadline_ms)
                except (ServiceError, httpx.HTTPError) as err:
                    out["errors"].append(repr(err))
                    continue
                out["client"].append(time.perf_counter() - tic - deadline_ms / 1000)
                out["server"].append(answer["seconds"] - deadline_ms / 1000)
                out["fallbacks"] += answer["fallback"]
                robot = model.action_index(answer["robot"])
                human = model.action_index(answer["human"])
                kernel.sample_step(
                    row, nxt, robot, human, model.params, rng, int(rng.random() < 0.5)
                )
                row, nxt = nxt, row
                state = model.decode(row)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--url", default=None, help="a running service on this machine")
    parser.add_argument("--cells", type=int, default=8)
    parser.add_argument("--deadline-ms", type=float, default=50.0)
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--max-decisions", type=int, default=20_000, help="per cell")
    parser.add_argument("--allocator", default="mcts")
    parser.add_argument("--options", default='{"time_limit": 0.04}')
    parser.add_argument("--n", type=int, default=5)
    args = parser.parse_args()
    if args.url is not None and not args.url.startswith(("http://127.", "http://localhost")):
        raise SystemExit("--url: allowed: a service on the loopback address only")

    process = None
    with tempfile.TemporaryDirectory() as folder:
        if args.url is None:
            process, url = start_service(Path(folder) / "sessions.sqlite")
        else:
            url = args.url
        try:
            run(url, args)
        finally:
            if process is not None:
                process.terminate()
                process.wait(timeout=30)


def run(url: str, args) -> None:
    options = json.loads(args.options)
    with Client(url) as client:
        sessions = [
            client.create_session({"n": args.n}, args.allocator, options=options, seed=i)
            for i in range(args.cells)
        ]
    config = ts.ConveyorConfig.from_dict(sessions[0]["configuration"]["config"])
    outs = [{"client": [], "server": [], "fallbacks": 0, "errors": []} for _ in sessions]
    stop_at = time.perf_counter() + args.seconds
    threads = [
        threading.Thread(
            target=cell,
            args=(url, s["id"], config, args.deadline_ms, stop_at, args.max_decisions, out, i),
        )
        for i, (s, out) in enumerate(zip(sessions, outs, strict=True))
    ]
    tic = time.perf_counter()
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    elapsed = time.perf_counter() - tic
    server = np.concatenate([o["server"] for o in outs]) * 1000
    seen = np.concatenate([o["client"] for o in outs]) * 1000
    fallbacks = sum(o["fallbacks"] for o in outs)
    errors = [e for o in outs for e in o["errors"]]
    with Client(url) as client:
        alive = sum(client.session(s["id"])["status"] == "ready" for s in sessions)
    print(
        f"{args.cells} cells, {args.allocator} {options}, deadline {args.deadline_ms} ms, "
        f"{elapsed:.1f} s on {os.cpu_count()} cores ({platform.processor() or platform.machine()})"
    )
    print(f"decisions answered: {len(server)} ({len(server) / elapsed:.1f} a second)")
    for label, values in (("service", server), ("cell", seen)):
        p50, p99 = np.percentile(values, [50, 99])
        print(
            f"past the deadline ({label}): p50 {p50:+.2f} ms, p99 {p99:+.2f} ms, "
            f"max {values.max():+.2f} ms"
        )
    print(f"fallbacks: {fallbacks} ({fallbacks / max(len(server), 1):.1%})")
    print(f"errors: {len(errors)}" + (f" (first: {errors[0]})" if errors else ""))
    print(f"sessions answering at the end: {alive} of {len(sessions)}")


if __name__ == "__main__":
    main()
