"""The real `taskstream serve` on the loopback address: killed with SIGKILL mid-run and
restarted, every session still answers and the loop resumes; a client that goes away
mid-request leaves its session usable."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

from taskstream.service import Client
from taskstream.service.store import SessionStore
from tests.service.test_service import STATE

ROOT = Path(__file__).resolve().parents[2]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def serve(store: Path, port: int) -> subprocess.Popen:
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
    }
    process = subprocess.Popen(
        [sys.executable, "-m", "taskstream.cli", "serve", "--host", "127.0.0.1",
         "--port", str(port), "--store", str(store), "--import-paths", "tests.service"],
        env=env, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
    )  # fmt: skip
    end = time.monotonic() + 120
    while time.monotonic() < end:
        if process.poll() is not None:
            raise RuntimeError(f"serve exited: {process.stderr.read().decode()[-2000:]}")
        try:
            httpx.get(f"http://127.0.0.1:{port}/sessions", timeout=1.0)
            return process
        except httpx.TransportError:
            time.sleep(0.1)
    process.kill()
    raise RuntimeError("serve did not start within 120 s")


@pytest.fixture
def server(tmp_path):
    """start() -> a base URL; every server started is killed at the end."""
    started = []
    store = tmp_path / "sessions.sqlite"

    def start() -> str:
        port = free_port()
        started.append(serve(store, port))
        return f"http://127.0.0.1:{port}"

    start.processes = started
    start.store = store
    yield start
    for process in started:
        if process.poll() is None:
            process.kill()
        process.wait(timeout=30)


def test_a_killed_service_restarts_with_its_sessions(server):
    url = server()
    with Client(url) as client:
        ids = [
            client.create_session({"n": 5}, "heuristic")["id"],
            client.create_session({"n": 5}, "random", seed=2)["id"],
        ]
        for session_id in ids:
            client.decide(session_id, STATE, deadline_ms=1000)
    kept = SessionStore(server.store)
    end = time.monotonic() + 30
    while time.monotonic() < end:  # the counters are written off the request's path
        if all(kept.get(i)[2]["decisions"] == 1 for i in ids):
            break
        time.sleep(0.05)
    kept.close()
    server.processes[-1].send_signal(signal.SIGKILL)
    server.processes[-1].wait(timeout=30)

    url = server()
    with Client(url) as client:
        for session_id in ids:
            kept = client.wait_ready(session_id, 120)
            assert kept["status"] == "ready"
            assert kept["counters"]["decisions"] == 1
            answer = client.decide(session_id, STATE, deadline_ms=1000)
            assert answer["fallback"] is False and answer["decision"] == 2


def test_a_client_gone_mid_request_leaves_the_session_usable(server):
    url = server()
    with Client(url) as client:
        session = client.create_session(
            {"n": 5}, "tests.service.helpers:SlowAllocator", options={"seconds": 0.4}
        )
        with pytest.raises(httpx.TimeoutException):
            httpx.post(
                f"{url}/sessions/{session['id']}/decide",
                json={"state": STATE, "deadline_ms": 1000},
                timeout=0.1,
            )
        answer = client.decide(session["id"], STATE, deadline_ms=3000)
        assert answer["robot"] == "goto_drop"
        assert client.session(session["id"])["counters"]["decisions"] == 2
