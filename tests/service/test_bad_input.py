"""Every malformed request is a 4xx naming the field's path, what was given and what is
allowed, in the library's own words, and leaves the session as it was."""

from __future__ import annotations

import pytest

from tests.service.test_service import STATE

HEURISTIC = {"name": "heuristic"}


@pytest.mark.parametrize(
    ("body", "path", "got", "words"),
    [
        ({"scenario": {"n": 0}, "allocator": HEURISTIC}, "scenario.n", 0, "allowed"),
        ({"scenario": {"nn": 5}, "allocator": HEURISTIC}, "scenario.nn", 5, "unknown key"),
        ({"scenario": {"preset": "x"}, "allocator": HEURISTIC}, "scenario.preset", "x", "spec"),
        ({"allocator": {"name": "nope"}}, "allocator.name", "nope", "heuristic"),
        (
            {"allocator": {"name": "mcts", "options": {"iterashuns": 5}}},
            "allocator.options.iterashuns",
            5,
            "unknown option",
        ),
        (
            {"allocator": {"name": "mcts", "options": {"iterations": 0}}},
            "allocator.options.iterations",
            0,
            "an integer >= 1",
        ),
        (
            {"allocator": {"name": "belief-search"}},
            "scenario.hidden",
            None,
            "hidden",
        ),
        ({"scenario": {"exact": True}, "allocator": HEURISTIC}, "scenario.exact", True, "one"),
        ({"scenario": {"n": [3, 5]}, "allocator": HEURISTIC}, "scenario", {"n": [3, 5]}, "sweep"),
        ({"allocator": HEURISTIC, "seed": -1}, "seed", -1, ">= 0"),
        ({"allocator": HEURISTIC, "colour": 1}, "colour", 1, "keys"),
        ({}, "allocator", None, "required"),
    ],
)
def test_a_bad_session_names_the_field(client, body, path, got, words):
    response = client.http.post("/sessions", json=body)
    assert response.status_code == 422, response.text
    error = response.json()["error"]
    assert error["path"] == path
    assert error["got"] == got
    assert words in error["message"]
    assert client.sessions() == []


def test_an_import_path_must_be_from_an_allowed_module(make_client):
    client = make_client(import_paths="")
    body = {"allocator": {"name": "tests.service.helpers:SlowAllocator"}}
    response = client.http.post("/sessions", json=body)
    assert response.status_code == 422
    error = response.json()["error"]
    assert error["path"] == "allocator.name"
    assert "import-paths" in error["message"]


def test_the_messages_are_the_experiment_files(client):
    from taskstream.experiments.spec import ExperimentFileError, from_tables

    with pytest.raises(ExperimentFileError) as err:
        from_tables(
            {
                "experiment": {"name": "x", "trials": 1},
                "allocator": [{"name": "heuristic"}],
                "scenario": [{"name": "s", "n": 0}],
            }
        )
    wanted = str(err.value).partition("scenario[0].n: ")[2]
    response = client.http.post("/sessions", json={"scenario": {"n": 0}, "allocator": HEURISTIC})
    assert response.json()["error"]["message"] == f"scenario.n: {wanted}"


def bad_states():
    human = STATE["human"]
    return [
        ({**STATE, "human": {**human, "pos": "roof"}}, "state.human.pos", "roof"),
        ({**STATE, "belt": [0, 1, 0]}, "state.belt", [0, 1, 0]),  # another configuration's
        ({**STATE, "packed": -2}, "state.packed", -2),
        ({**STATE, "human": {**human, "tiredness": 9.5}}, "state.human.tiredness", 9.5),
        ({k: v for k, v in STATE.items() if k != "robot"}, "state", None),
        ({**STATE, "robot": "home"}, "state.robot", "home"),
    ]


@pytest.mark.parametrize(("state", "path", "got"), bad_states())
def test_an_impossible_state_names_the_field_and_changes_nothing(client, state, path, got):
    session = client.create_session({"n": 5}, "heuristic")
    response = client.http.post(
        f"/sessions/{session['id']}/decide", json={"state": state, "deadline_ms": 100}
    )
    assert response.status_code == 422, response.text
    error = response.json()["error"]
    assert error["path"] == path
    if got is not None:
        assert error["got"] == got
    assert "allowed" in error["message"]
    assert client.session(session["id"])["counters"]["decisions"] == 0


@pytest.mark.parametrize(
    ("deadline", "allowed"),
    [(0, "> 0"), (-5, "> 0"), ("5", "a number"), (None, "a number"), (1e9, "at most")],
)
def test_a_deadline_must_be_a_positive_number(client, deadline, allowed):
    session = client.create_session({"n": 5}, "heuristic")
    response = client.http.post(
        f"/sessions/{session['id']}/decide", json={"state": STATE, "deadline_ms": deadline}
    )
    assert response.status_code == 422
    error = response.json()["error"]
    assert error["path"] == "deadline_ms"
    assert allowed in error["allowed"]
    assert error["got"] == deadline


def test_a_missing_deadline_or_state(client):
    session = client.create_session({"n": 5}, "heuristic")
    url = f"/sessions/{session['id']}/decide"
    assert client.http.post(url, json={"state": STATE}).json()["error"]["path"] == "deadline_ms"
    assert client.http.post(url, json={"deadline_ms": 5}).json()["error"]["path"] == "state"


def test_an_unknown_session_is_a_404(client):
    for method, url in (
        ("GET", "/sessions/nope"),
        ("DELETE", "/sessions/nope"),
        ("POST", "/sessions/nope/decide"),
    ):
        body = {"state": STATE, "deadline_ms": 10} if method == "POST" else None
        response = client.http.request(method, url, json=body)
        assert response.status_code == 404
        assert response.json()["error"] == {
            "path": "session_id",
            "got": "nope",
            "allowed": "the id of a session that exists",
            "message": response.json()["error"]["message"],
        }


def test_an_oversized_or_broken_body(make_client):
    client = make_client(max_body_bytes=2000)
    big = {"scenario": {"name": "x" * 5000}, "allocator": HEURISTIC}
    response = client.http.post("/sessions", json=big)
    assert response.status_code == 413
    assert response.json()["error"]["allowed"] == "at most 2000 bytes"
    broken = client.http.post(
        "/sessions", content=b"{not json", headers={"content-type": "application/json"}
    )
    assert broken.status_code == 422
    assert broken.json()["error"]["path"] == "(body)"
