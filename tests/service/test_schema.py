"""schemathesis, stateful over the served schema through the ASGI app: sequences of
calls that follow the schema's links (a session made, then read, decided, observed,
reset, deleted) never get a 5xx, and every answer matches the schema, a pair's sessions
and a team's. The schema describes both forms, and its examples are what the service
does."""

from __future__ import annotations

import json
import time

import pytest

schemathesis = pytest.importorskip("schemathesis")

from fastapi.testclient import TestClient  # noqa: E402
from hypothesis import HealthCheck, settings  # noqa: E402
from schemathesis.checks import not_a_server_error  # noqa: E402
from schemathesis.specs.openapi.checks import (  # noqa: E402
    content_type_conformance,
    response_schema_conformance,
    status_code_conformance,
)

import taskstream as ts  # noqa: E402
from taskstream.conveyor import ConveyorState  # noqa: E402
from taskstream.service import Client, ServiceSettings, create_app  # noqa: E402

CHECKS = [
    not_a_server_error,
    status_code_conformance,
    content_type_conformance,
    response_schema_conformance,
]


START = ConveyorState.initial(3).to_dict()


def test_every_model_in_the_schema_is_documented(tmp_path):
    app = create_app(ServiceSettings(store=str(tmp_path / "s.sqlite")))
    schema = app.openapi()
    for name, model in schema["components"]["schemas"].items():
        assert model.get("description"), name
    for path, operations in schema["paths"].items():
        for method, operation in operations.items():
            assert operation.get("description") or operation.get("summary"), (method, path)


#: Every other session is made with one of these (cheap) allocators, so that the links
#: are followed to sessions that exist; the rest have generated bodies.
CHOICES = [
    {"name": "heuristic"},
    {"name": "random"},
    {"name": "mcts", "options": {"iterations": 20}},
]


def test_stateful_calls_never_fail_the_schema(tmp_path):
    app = create_app(ServiceSettings(store=str(tmp_path / "s.sqlite"), max_sessions=8))
    service = app.state.service
    schema = schemathesis.openapi.from_asgi("/openapi.json", app)
    machine = schema.as_state_machine()

    class Machine(machine):
        def before_call(self, case):
            if case.method.upper() == "POST" and case.path == "/sessions":
                # chosen by the drawn body itself, so that a replay makes the same calls
                drawn = len(json.dumps(case.body, default=str))
                if drawn % 2:
                    choice = CHOICES[(drawn // 2) % len(CHOICES)]
                    case.body = {"scenario": {"n": 3}, "allocator": choice, "seed": 1}
            if case.method.upper() == "POST" and case.path.endswith("/decide"):
                drawn = len(json.dumps(case.body, default=str))
                if drawn % 2:  # a state the sessions above take
                    case.body = {"state": START, "deadline_ms": 1 + drawn % 100}

        def validate_response(self, response, case, additional_checks=None, **kwargs):
            case.validate_response(response, checks=CHECKS)

        def teardown(self):
            for session_id in service.store.ids():  # each scenario starts with none
                service.store.remove(session_id)
                session = service.sessions.pop(session_id, None)
                if session is not None:
                    session.close()

    Machine.run(
        settings=settings(
            max_examples=40,
            stateful_step_count=6,
            deadline=None,
            database=None,
            derandomize=True,
            suppress_health_check=list(HealthCheck),
        )
    )


def _operation(schema: dict, path: str) -> dict:
    return schema["paths"][path]["post"]


def test_the_schema_describes_a_pairs_and_a_teams_forms(tmp_path):
    schema = create_app(ServiceSettings(store=str(tmp_path / "s.sqlite"))).openapi()
    decide = _operation(schema, "/sessions/{session_id}/decide")
    answer = decide["responses"]["200"]["content"]["application/json"]
    refs = [option["$ref"].rpartition("/")[2] for option in answer["schema"]["anyOf"]]
    assert refs == ["Decision", "TeamDecision"]
    assert set(answer["examples"]) == {"pair", "team"}
    components = schema["components"]["schemas"]
    assert {"robot", "human"} <= set(components["Decision"]["required"])
    assert "actions" in components["TeamDecision"]["required"]
    for path in ("/sessions", "/sessions/{session_id}/decide"):
        examples = _operation(schema, path)["requestBody"]["content"]["application/json"]
        assert set(examples["examples"]) == {"pair", "team"}, path
    state = components["DecideRequest"]["properties"]["state"]
    assert [("human" in e, "humans" in e) for e in state["examples"]] == [
        (True, False),
        (False, True),
    ]


def test_the_schemas_examples_are_what_the_service_does(tmp_path):
    """Each form's session example is made, its decide example decided, and the answer is
    of the form the schema shows; the team's example answer is Algorithm 1's."""
    app = create_app(ServiceSettings(store=str(tmp_path / "s.sqlite"), search_processes=0))
    schema = app.openapi()
    made = _operation(schema, "/sessions")["requestBody"]["content"]["application/json"]
    asked = _operation(schema, "/sessions/{session_id}/decide")["requestBody"]["content"]
    shown = _operation(schema, "/sessions/{session_id}/decide")["responses"]["200"]["content"]
    with TestClient(app) as http:
        client = Client(http=http)
        for form in ("pair", "team"):
            body = made["examples"][form]["value"]
            session = client.wait_ready(http.post("/sessions", json=body).json()["id"])
            assert session["status"] == "ready", session["error"]
            request = asked["application/json"]["examples"][form]["value"]
            response = http.post(f"/sessions/{session['id']}/decide", json=request)
            assert response.status_code == 200, response.text
            answer = response.json()
            example = shown["application/json"]["examples"][form]["value"]
            assert set(example) <= set(answer)
            if form == "team":
                assert list(answer["actions"]) == session["configuration"]["agents"]
                config = ts.ConveyorConfig.from_dict(session["configuration"]["config"])
                model = ts.ConveyorModel(config)
                joint = ts.make_allocator("heuristic", model, seed=body["seed"]).act(
                    model.state_from_dict(request["state"])
                )
                chosen = map(model.action_name, model.agent_actions(model.joint_action(joint)))
                rule = dict(zip(model.agent_names, chosen, strict=True))
                assert answer["actions"] == rule == example["actions"]
            else:
                assert "actions" not in answer


#: The team's sessions of the stateful run below, and a state they take.
TEAM_SCENARIO = {"n": 3, "humans": 2, "robots": 2}
TEAM_START = ts.ConveyorModel(ts.ConveyorConfig(**TEAM_SCENARIO)).initial_state().to_dict()
TEAM_CHOICES = [
    {"name": "heuristic"},
    {"name": "random"},
    {"name": "mcts", "options": {"iterations": 20}},
    {"name": "oracle"},  # a pair's only: refused
]


def test_stateful_team_calls_never_fail_the_schema(tmp_path):
    """As the pair's run above, with team sessions, a team's state and a pair's; the
    sessions' searches in threads here, which a search process would not change."""
    app = create_app(
        ServiceSettings(store=str(tmp_path / "s.sqlite"), max_sessions=8, search_processes=0)
    )
    service = app.state.service
    schema = schemathesis.openapi.from_asgi("/openapi.json", app)
    machine = schema.as_state_machine()

    class Machine(machine):
        def before_call(self, case):
            drawn = len(json.dumps(case.body, default=str))
            if case.method.upper() == "POST" and case.path == "/sessions" and drawn % 2:
                choice = TEAM_CHOICES[(drawn // 2) % len(TEAM_CHOICES)]
                case.body = {"scenario": TEAM_SCENARIO, "allocator": choice, "seed": 1}
            if case.method.upper() == "POST" and case.path.endswith("/decide"):
                state = TEAM_START if drawn % 3 else START  # a pair's is refused
                case.body = {"state": state, "deadline_ms": 1 + drawn % 100}

        def validate_response(self, response, case, additional_checks=None, **kwargs):
            case.validate_response(response, checks=CHECKS)

        def teardown(self):
            for session_id in service.store.ids():
                service.store.remove(session_id)
                session = service.sessions.pop(session_id, None)
                if session is not None:
                    session.close()

    Machine.run(
        settings=settings(
            max_examples=30,
            stateful_step_count=6,
            deadline=None,
            database=None,
            derandomize=True,
            suppress_health_check=list(HealthCheck),
        )
    )


def test_a_teams_answers_match_the_schema(tmp_path):
    """The team's calls, each checked as schemathesis checks the stateful runs' answers:
    made, read, decided by the allocator (with its explanation) and by the fallback,
    refused."""
    app = create_app(
        ServiceSettings(
            store=str(tmp_path / "s.sqlite"), search_processes=0, import_paths="tests.service"
        )
    )
    schema = schemathesis.openapi.from_asgi("/openapi.json", app)  # it runs the lifespan
    make, read = schema["/sessions"]["POST"], schema["/sessions/{session_id}"]["GET"]
    decide = schema["/sessions/{session_id}/decide"]["POST"]

    def call(operation, body=None, **path):
        given = {} if body is None else {"body": body}
        case = operation.Case(path_parameters=path or None, **given)
        response = case.call()
        case.validate_response(response, checks=CHECKS)
        return response

    forms = []
    for allocator, deadline_ms in (
        ({"name": "mcts", "options": {"iterations": 20}}, 5000),
        ({"name": "tests.service.helpers:SlowAllocator", "options": {"seconds": 0.2}}, 20),
    ):
        made = call(make, {"scenario": TEAM_SCENARIO, "allocator": allocator, "seed": 1})
        assert made.status_code == 201
        session_id = made.json()["id"]
        end = time.monotonic() + 300
        while call(read, session_id=session_id).json()["status"] == "building":
            assert time.monotonic() < end
            time.sleep(0.05)
        body = {"state": TEAM_START, "deadline_ms": deadline_ms}
        answer = call(decide, body, session_id=session_id)
        assert answer.status_code == 200
        forms.append((answer.json()["fallback"], answer.json()["explanation"] is not None))
        refused = call(decide, {"state": START, "deadline_ms": 50}, session_id=session_id)
        assert refused.status_code == 422
    assert forms == [(False, True), (True, False)]
    assert (
        call(make, {"scenario": TEAM_SCENARIO, "allocator": {"name": "oracle"}}).status_code == 422
    )
