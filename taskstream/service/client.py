"""`Client`: the service's calls from Python (httpx), for a cell's controller or a test.

with Client("http://127.0.0.1:8000") as client:
    session = client.create_session({"n": 5}, "mcts", options={"iterations": 200})
    answer = client.decide(session["id"], state, deadline_ms=50)
    answer["robot"], answer["human"], answer["fallback"]

A team's session (`{"humans": 2, "robots": 2}`) takes a TeamState (or its dict) and
answers `answer["actions"]`, every agent's action by name (robot_0, ..., human_0, ...).
"""

from __future__ import annotations

import time

import httpx


class ServiceError(Exception):
    """A 4xx answer: `status`, and `error` (path, message, allowed, got)."""

    def __init__(self, status: int, error: dict) -> None:
        super().__init__(f"{status}: {error.get('message', error)}")
        self.status = status
        self.error = error


class Client:
    """The service's endpoints as methods; `http` an httpx.Client of one's own (a test's
    Starlette TestClient, which calls the ASGI app in process)."""

    def __init__(
        self,
        base_url: str = "http://127.0.0.1:8000",
        *,
        token: str | None = None,
        timeout: float = 60.0,
        http: httpx.Client | None = None,
    ) -> None:
        if http is None:
            http = httpx.Client(base_url=base_url, timeout=timeout)
        if token:
            http.headers["Authorization"] = f"Bearer {token}"
        self.http = http

    def __enter__(self) -> Client:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self.http.close()

    def _call(self, method: str, path: str, body: dict | None = None) -> dict | None:
        response = self.http.request(method, path, json=body)
        if response.status_code >= 400:
            try:
                error = response.json().get("error", {})
            except ValueError:
                error = {"message": response.text}
            raise ServiceError(response.status_code, error)
        return response.json() if response.content else None

    # --- sessions -------------------------------------------------------------------
    def create_session(
        self,
        scenario: dict | None = None,
        allocator: str = "heuristic",
        *,
        preset: str | None = None,
        options: dict | None = None,
        seed: int = 0,
        wait: float | None = 300.0,
    ) -> dict:
        """Make a session (the scenario as an experiment file's table); with `wait`, poll
        until it is built (at most that many seconds) and return it then."""
        choice = {"name": allocator, "options": options or {}}
        if preset is not None:
            choice["preset"] = preset
        body = {"scenario": scenario or {}, "allocator": choice, "seed": seed}
        session = self._call("POST", "/sessions", body)
        if wait is not None:
            session = self.wait_ready(session["id"], wait)
        return session

    def wait_ready(self, session_id: str, timeout: float = 300.0) -> dict:
        """The session once its status is no longer 'building' ('ready' or 'failed')."""
        end = time.monotonic() + timeout
        pause = 0.01
        while True:
            session = self.session(session_id)
            if session["status"] != "building" or time.monotonic() > end:
                return session
            time.sleep(pause)
            pause = min(pause * 2, 0.5)

    def session(self, session_id: str) -> dict:
        return self._call("GET", f"/sessions/{session_id}")

    def sessions(self) -> list[dict]:
        return self._call("GET", "/sessions")["sessions"]

    def delete_session(self, session_id: str) -> None:
        self._call("DELETE", f"/sessions/{session_id}")

    def reset(self, session_id: str, seed: int | None = None) -> dict:
        return self._call("POST", f"/sessions/{session_id}/reset", {"seed": seed})

    # --- decisions ------------------------------------------------------------------
    def decide(self, session_id: str, state=None, *, deadline_ms: float = 1000.0) -> dict:
        """The joint action for `state` (a ConveyorState, a team's TeamState, or its JSON
        dict; none for a session that observes) within `deadline_ms`."""
        body = {"deadline_ms": float(deadline_ms)}
        if state is not None:
            body["state"] = state.to_dict() if hasattr(state, "to_dict") else state
        return self._call("POST", f"/sessions/{session_id}/decide", body)

    def observe(self, session_id: str, observation) -> dict:
        """Feed what was seen (an Observation or its JSON dict); returns the belief."""
        if hasattr(observation, "to_dict"):
            observation = observation.to_dict()
        return self._call("POST", f"/sessions/{session_id}/observe", {"observation": observation})
