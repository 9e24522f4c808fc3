"""schemathesis, stateful over the served schema through the ASGI app: sequences of
calls that follow the schema's links (a session made, then read, decided, observed,
reset, deleted) never get a 5xx, and every answer matches the schema."""

from __future__ import annotations

import json

import pytest

schemathesis = pytest.importorskip("schemathesis")

from hypothesis import HealthCheck, settings  # noqa: E402
from schemathesis.checks import not_a_server_error  # noqa: E402
from schemathesis.specs.openapi.checks import (  # noqa: E402
    content_type_conformance,
    response_schema_conformance,
    status_code_conformance,
)

from taskstream.conveyor import ConveyorState  # noqa: E402
from taskstream.service import ServiceSettings, create_app  # noqa: E402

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
