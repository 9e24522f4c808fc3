"""The service through its HTTP API, in process: sessions, decisions, the fallback, bad
input, the token, a restart on the same store."""

from __future__ import annotations

import threading
import time

import pytest

import taskstream as ts
from taskstream.service import ServiceError
from tests.service import helpers

STATE = {
    "time_step": 3,
    "belt": [0, 1, 0, 1, 1],
    "packed": 0,
    "missed": 0,
    "human": {"pos": 1, "has_box": False, "tiredness": 1.319, "time_since_rest": 2},
    "robot": {"pos": 3, "has_box": False},
}


def heuristic_choice(state: dict, seed: int = 0, **scenario) -> tuple[str, str]:
    model = ts.ConveyorModel(ts.ConveyorConfig(**scenario))
    robot, human = ts.make_allocator("heuristic", model, seed=seed).act(
        model.state_from_dict(state)
    )
    return model.action_name(robot), model.action_name(human)


def test_a_session_is_made_read_and_ended(client):
    response = client.http.post(
        "/sessions", json={"scenario": {"n": 5}, "allocator": {"name": "heuristic"}}
    )
    assert response.status_code == 201
    made = response.json()
    assert response.headers["location"] == f"/sessions/{made['id']}"
    session = client.wait_ready(made["id"])
    assert session["status"] == "ready"
    assert session["configuration"]["config"]["n"] == 5
    assert session["counters"]["decisions"] == 0
    assert [s["id"] for s in client.sessions()] == [made["id"]]
    client.delete_session(made["id"])
    with pytest.raises(ServiceError) as err:
        client.session(made["id"])
    assert err.value.status == 404
    assert err.value.error["path"] == "session_id"


def test_a_decision_is_the_allocators_and_counted(client):
    session = client.create_session({"n": 5}, "heuristic")
    answer = client.decide(session["id"], STATE, deadline_ms=1000)
    assert (answer["robot"], answer["human"]) == heuristic_choice(STATE, n=5)
    assert answer["fallback"] is False and answer["reason"] is None
    assert answer["decision"] == 1
    assert 0 < answer["seconds"] < 1.0
    assert client.session(session["id"])["counters"]["searched"] == 1


def test_mcts_explains_its_choice(client):
    session = client.create_session({"n": 5}, "mcts", options={"iterations": 40}, seed=4)
    answer = client.decide(session["id"], STATE, deadline_ms=5000)
    assert answer["fallback"] is False
    explanation = answer["explanation"]
    assert explanation["iterations"] == 40
    best = explanation["best"]
    assert [best[0][0], best[0][1]] == [answer["robot"], answer["human"]]
    visits = [b[2] for b in best]
    assert visits == sorted(visits, reverse=True)


def test_an_allocator_past_its_deadline_gets_the_fallback_in_time(client):
    session = client.create_session(
        {"n": 5}, "tests.service.helpers:SlowAllocator", options={"seconds": 0.3}
    )
    tic = time.perf_counter()
    answer = client.decide(session["id"], STATE, deadline_ms=30)
    assert time.perf_counter() - tic < 0.25  # not held for the search
    assert answer["fallback"] is True and answer["reason"] == "deadline"
    assert answer["seconds"] < 0.25  # (how close to the deadline: benchmarks/service_load.py)
    assert (answer["robot"], answer["human"]) == heuristic_choice(STATE, n=5)
    assert answer["explanation"] is None
    # The overrunning search ends by itself; the next request waits for it, in order.
    later = client.decide(session["id"], STATE, deadline_ms=2000)
    assert later["fallback"] is False and later["robot"] == "goto_drop"
    counters = client.session(session["id"])["counters"]
    assert counters["fallbacks"] == 1 and counters["searched"] == 1
    assert counters["searches_past_deadline"] == 1


def test_a_failing_allocator_is_answered_by_the_fallback(client):
    session = client.create_session({"n": 5}, "tests.service.helpers:FailingAllocator")
    answer = client.decide(session["id"], STATE, deadline_ms=500)
    assert answer["fallback"] is True and answer["reason"] == "failed"
    assert "broken on purpose" in client.session(session["id"])["error"]


def test_requests_on_one_session_are_served_in_order(client):
    session = client.create_session(
        {"n": 5}, "tests.service.helpers:RecordingAllocator", options={"seconds": 0.08}
    )
    helpers.SEEN.clear()
    steps = list(range(3, 9))
    threads = []
    for t in steps:
        state = {**STATE, "time_step": t}
        thread = threading.Thread(
            target=client.decide, args=(session["id"], state), kwargs={"deadline_ms": 5000}
        )
        thread.start()
        threads.append(thread)
        time.sleep(0.03)  # each request arrives after the one before
    for thread in threads:
        thread.join()
    assert steps == helpers.SEEN


def test_a_restarted_service_answers_for_the_same_sessions(make_client):
    first = make_client()
    session = first.create_session({"n": 4, "lr_bias": 1}, "heuristic", seed=3)
    state = {**STATE, "belt": [0, 1, 0, 1]}
    before = first.decide(session["id"], state, deadline_ms=1000)
    make_client.stop(first)  # the service stops

    second = make_client()
    kept = second.wait_ready(session["id"])
    assert kept["status"] == "ready"
    assert kept["configuration"]["config"]["lr_bias"] == 1
    assert kept["counters"]["decisions"] == 1 and kept["counters"]["restarts"] == 1
    after = second.decide(session["id"], state, deadline_ms=1000)
    assert (after["robot"], after["human"]) == (before["robot"], before["human"])
    assert after["decision"] == 2


def test_the_token_is_required_when_set(make_client):
    client = make_client(token="s3cret")
    response = client.http.get("/sessions")
    assert response.status_code == 401
    assert response.json()["error"]["path"] == "headers.authorization"
    wrong = client.http.get("/sessions", headers={"Authorization": "Bearer nope"})
    assert wrong.status_code == 401
    assert client.http.get("/openapi.json").status_code == 401
    right = client.http.get("/sessions", headers={"Authorization": "Bearer s3cret"})
    assert right.status_code == 200


def test_the_session_limit_is_a_429(make_client):
    client = make_client(max_sessions=1)
    client.create_session({}, "random", wait=None)
    with pytest.raises(ServiceError) as err:
        client.create_session({}, "random", wait=None)
    assert err.value.status == 429


def test_a_reset_reseeds_the_allocator(client):
    session = client.create_session({"n": 5}, "random", seed=1)
    first = [client.decide(session["id"], STATE)["robot"] for _ in range(6)]
    client.reset(session["id"], 1)
    again = [client.decide(session["id"], STATE)["robot"] for _ in range(6)]
    assert again == first
    assert client.session(session["id"])["counters"]["resets"] == 1


def test_sessions_in_a_search_process(make_client):
    client = make_client(search_processes=1)
    fast = client.create_session({"n": 5}, "heuristic")["id"]
    slow = client.create_session(
        {"n": 5}, "tests.service.helpers:SlowAllocator", options={"seconds": 0.3}
    )["id"]
    answer = client.decide(fast, STATE, deadline_ms=5000)
    assert answer["fallback"] is False
    assert (answer["robot"], answer["human"]) == heuristic_choice(STATE, n=5)
    assert client.decide(slow, STATE, deadline_ms=30)["reason"] == "deadline"
    assert client.decide(slow, STATE, deadline_ms=30)["reason"] == "deadline"  # dropped
    later = client.decide(slow, STATE, deadline_ms=5000)
    assert later["fallback"] is False and later["robot"] == "goto_drop"
    counters = client.session(slow)["counters"]
    assert (counters["decisions"], counters["fallbacks"], counters["searched"]) == (3, 2, 1)
    assert counters["searches_past_deadline"] == 1  # the dropped one never ran
