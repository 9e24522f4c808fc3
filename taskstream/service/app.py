"""The HTTP service (FastAPI): sessions, decisions within a deadline, observations.

`create_app(settings)` builds the ASGI app; `taskstream serve` runs it on uvicorn. The
endpoints and their rules are docs/service.md's. A session is a pair's or a team's: a
team's decisions take a `TeamState`'s JSON and name every agent's action (`TeamDecision`),
a pair's keep their own forms.
"""

from __future__ import annotations

import asyncio
import hmac
import json
import sys
import time
import uuid
from concurrent.futures import ThreadPoolExecutor
from contextlib import asynccontextmanager
from datetime import UTC, datetime
from functools import partial
from typing import Annotated

import anyio
from fastapi import Body, FastAPI, Request, Response
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from ..allocators import HeuristicAllocator
from ..conveyor import ConveyorConfig, ConveyorModel
from .errors import RequestError, from_message, unknown_session
from .models import (
    STATE_EXAMPLE,
    TEAM_ACTIONS_EXAMPLE,
    TEAM_SCENARIO_EXAMPLE,
    TEAM_STATE_EXAMPLE,
    DecideRequest,
    Decision,
    ErrorBody,
    ObserveAnswer,
    ObserveRequest,
    ResetRequest,
    SessionCreate,
    SessionInfo,
    SessionList,
    TeamDecision,
)
from .sessions import Session, check_request, parse_observation
from .settings import ServiceSettings
from .store import SessionStore
from .workers import SearchPool

_ERRORS = {
    code: {"model": ErrorBody, "description": text}
    for code, text in (
        (401, "no or a wrong API token"),
        (404, "no such session"),
        (409, "the request does not fit the session's state"),
        (413, "the body is larger than the service allows"),
        (422, "a field is malformed: its path, what was given, what is allowed"),
        (429, "the service keeps as many sessions as it allows"),
    )
}
_LINKS = {
    "GetSession": {
        "operationId": "get_session",
        "parameters": {"session_id": "$response.body#/id"},
        "description": "the session just made",
    },
    "Decide": {
        "operationId": "decide",
        "parameters": {"session_id": "$response.body#/id"},
        "description": "a decision of the session just made",
    },
    "Observe": {
        "operationId": "observe",
        "parameters": {"session_id": "$response.body#/id"},
        "description": "an observation for the session just made",
    },
    "Reset": {
        "operationId": "reset_session",
        "parameters": {"session_id": "$response.body#/id"},
        "description": "a new trial of the session just made",
    },
    "DeleteSession": {
        "operationId": "delete_session",
        "parameters": {"session_id": "$response.body#/id"},
        "description": "the end of the session just made",
    },
}
_ARRIVAL = "taskstream.arrival"
#: The bodies of both forms, as the schema's named examples (a pair's, a team's).
_SESSION_EXAMPLES = {
    "pair": {
        "summary": "a pair (one human, one robot)",
        "value": {
            "scenario": {"n": 5, "arrivals": "paper"},
            "allocator": {"name": "mcts", "options": {"iterations": 200}},
            "seed": 0,
        },
    },
    "team": {
        "summary": "a team of 2 humans and 2 robots, human_1 with its own lr_bias",
        "value": {
            "scenario": TEAM_SCENARIO_EXAMPLE,
            "allocator": {"name": "heuristic"},
            "seed": 0,
        },
    },
}
_DECIDE_EXAMPLES = {
    "pair": {
        "summary": "a pair's state (ConveyorState.to_dict)",
        "value": {"state": STATE_EXAMPLE, "deadline_ms": 50},
    },
    "team": {
        "summary": "a team's state (TeamState.to_dict), of the team session's example",
        "value": {"state": TEAM_STATE_EXAMPLE, "deadline_ms": 50},
    },
}
_DECISION_EXAMPLES = {
    "pair": {
        "summary": "a pair's decision (Decision)",
        "value": {
            "robot": "goto_3",
            "human": "pickup",
            "fallback": False,
            "reason": None,
            "seconds": 0.0412,
            "search_seconds": 0.0405,
            "deadline_ms": 50.0,
            "decision": 17,
            "explanation": {
                "iterations": 2210,
                "seconds": 0.0405,
                "nodes": 2211,
                "best": [["goto_3", "pickup", 801, 1.93]],
            },
        },
    },
    "team": {
        "summary": "a team's decision (TeamDecision), every agent's action by name",
        "value": {
            "actions": TEAM_ACTIONS_EXAMPLE,
            "fallback": False,
            "reason": None,
            "seconds": 0.0011,
            "search_seconds": 0.0004,
            "deadline_ms": 50.0,
            "decision": 1,
            "explanation": None,
        },
    },
}


def _responses(*codes: int) -> dict:
    return {code: _ERRORS[code] for code in (401, 422, *codes)}


class Service:
    """The sessions in memory, the store behind them, and the settings."""

    def __init__(self, settings: ServiceSettings) -> None:
        self.settings = settings
        self.store = SessionStore(settings.store)
        self.sessions: dict[str, Session] = {}
        self.pool = SearchPool(settings.search_processes)
        """Where the sessions' allocators run (threads here when its size is 0)."""
        self._writes = ThreadPoolExecutor(1, thread_name_prefix="store")
        """Counter updates, written in order off the requests' path."""

    def session(self, session_id: str) -> Session:
        """The session in memory, rebuilt from the store if this process has not got it
        (after a restart, or in another worker); a RequestError 404 if it is not kept."""
        if not self.store.exists(session_id):
            dropped = self.sessions.pop(session_id, None)
            if dropped is not None:  # deleted through another worker
                dropped.close()
            raise unknown_session(session_id)
        session = self.sessions.get(session_id)
        if session is None:
            kept = self.store.get(session_id)
            if kept is None:
                raise unknown_session(session_id)
            session = self.restore(session_id, *kept)
        return session

    def restore(self, session_id: str, created: str, request: dict, counters: dict) -> Session:
        counters = {**counters, "restarts": counters.get("restarts", 0) + 1}
        checked = check_request(request, self.settings.modules)
        session = Session(session_id, checked, created, counters, self.pool.runner(session_id))
        self.sessions[session_id] = session
        self.save(session)
        return session

    def restore_all(self) -> None:
        for session_id in self.store.ids():
            if session_id not in self.sessions:
                kept = self.store.get(session_id)
                if kept is not None:
                    try:
                        self.restore(session_id, *kept)
                    except RequestError:  # a request this version no longer takes
                        continue

    def save(self, session: Session) -> None:
        self._writes.submit(self.store.update_counters, session.id, session.snapshot())

    def close(self) -> None:
        for session in self.sessions.values():
            session.close()
        self._writes.shutdown(wait=True)
        self.store.close()
        self.pool.close()


def _info(session: Session) -> dict:
    return {
        "id": session.id,
        "status": session.status,
        "error": session.error,
        "created": session.created,
        "configuration": session.request.configuration(),
        "observes": session.observes,
        "counters": session.snapshot(),
        "belief": session.belief_summary(),
    }


class _Gate:
    """ASGI middleware: stamps the request's arrival (deadlines count from it), checks
    the token, and refuses an oversized body before any route reads it."""

    def __init__(self, app, settings: ServiceSettings) -> None:
        self.app = app
        self.settings = settings
        self.token = None if settings.token is None else f"Bearer {settings.token}".encode()

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        scope[_ARRIVAL] = time.perf_counter()
        headers = dict(scope.get("headers") or [])
        if self.token is not None:
            given = headers.get(b"authorization", b"")
            if not hmac.compare_digest(given, self.token):
                await _send_error(
                    send,
                    RequestError(
                        401,
                        "headers.authorization",
                        "authorization: missing or wrong; allowed: 'Bearer <the service's token>'",
                        allowed="Bearer <the service's token>",
                    ),
                    {"www-authenticate": "Bearer"},
                )
                return
        limit = self.settings.max_body_bytes
        too_large = RequestError(
            413,
            "(body)",
            f"body: larger than {limit} bytes; allowed: at most {limit} bytes",
            allowed=f"at most {limit} bytes",
        )
        declared = headers.get(b"content-length")
        if declared is not None and declared.isdigit() and int(declared) > limit:
            await _send_error(send, too_large)
            return
        body, more = b"", True
        while more:
            message = await receive()
            if message["type"] != "http.request":
                return  # the client went away before sending its body
            body += message.get("body", b"")
            more = message.get("more_body", False)
            if len(body) > limit:
                await _send_error(send, too_large)
                return
        replayed = False

        async def replay():
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)


async def _send_error(send, error: RequestError, extra: dict | None = None) -> None:
    payload = json.dumps(error.body()).encode()
    headers = [
        (b"content-type", b"application/json"),
        (b"content-length", str(len(payload)).encode()),
    ]
    headers += [(k.encode(), v.encode()) for k, v in (extra or {}).items()]
    await send({"type": "http.response.start", "status": error.status, "headers": headers})
    await send({"type": "http.response.body", "body": payload})


_PYDANTIC_ALLOWED = {
    "missing": "a value: the key is required",
    "extra_forbidden": "only the keys the schema lists",
    "int_type": "an integer",
    "float_type": "a number",
    "finite_number": "a finite number",
    "string_type": "a string",
    "dict_type": "an object",
    "model_type": "an object",
    "model_attributes_type": "an object",
    "json_invalid": "a JSON body",
    "json_type": "a JSON body",
    "bool_type": "true or false",
}


def _validation_error(err: RequestValidationError) -> RequestError:
    """pydantic's first complaint in the service's shape."""
    first = err.errors()[0]
    loc = [p for p in first.get("loc", ()) if p not in ("body",)]
    kind = first.get("type", "")
    if kind == "json_invalid":
        loc = []
    path = ".".join(str(p) for p in loc) or "(body)"
    ctx = first.get("ctx") or {}
    if kind == "greater_than":
        allowed = f"a number > {ctx.get('gt')}"
    elif kind == "greater_than_equal":
        allowed = f"a number >= {ctx.get('ge')}"
    else:
        allowed = _PYDANTIC_ALLOWED.get(kind, first.get("msg", "see the schema"))
    given = first.get("input")
    if kind == "missing":
        message = f"{path}: missing; allowed: {allowed}"
        given = None
    elif kind == "json_invalid":
        message = f"body: not JSON ({ctx.get('error', first.get('msg'))}); allowed: {allowed}"
        given = None
    else:
        message = f"{path}: got {_short(given)}; allowed: {allowed}"
    try:
        json.dumps(given)
    except (TypeError, ValueError):
        given = repr(given)
    return RequestError(422, path, message, allowed=allowed, got=given)


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= 200 else text[:197] + "..."


def create_app(settings: ServiceSettings | None = None) -> FastAPI:
    """The ASGI app over a store (settings.store) and its sessions."""
    settings = settings or ServiceSettings.from_env()
    service = Service(settings)

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        # Searches on the sessions' threads hand the GIL back often; the event loop,
        # which answers fallbacks at the deadline, then waits little for it.
        sys.setswitchinterval(0.0005)
        for config in (ConveyorConfig(), ConveyorConfig(humans=2, robots=2)):
            model = ConveyorModel(config)  # compile the fallbacks: a pair's rule, a team's
            HeuristicAllocator(model, seed=0).act(model.initial_state())
        await anyio.to_thread.run_sync(service.restore_all)
        yield
        service.close()

    app = FastAPI(
        title="taskstream service",
        version="1",
        summary="Task allocation decisions for a human-robot cell, within a deadline.",
        description="Sessions (one scenario and one allocator, built once), decisions "
        "within a deadline with Algorithm 1 as the flagged fallback, observations for "
        "the allocators that plan for a hidden human. A session is a pair's (one human, "
        "one robot) or a team's (`humans`, `robots`): a team's states list its humans and "
        "robots, and its decisions name every agent's action. See docs/service.md.",
        lifespan=lifespan,
    )
    app.state.service = service
    app.add_middleware(_Gate, settings=settings)

    @app.exception_handler(RequestError)
    async def bad_request(request: Request, err: RequestError):
        return JSONResponse(err.body(), status_code=err.status)

    @app.exception_handler(RequestValidationError)
    async def malformed(request: Request, err: RequestValidationError):
        return JSONResponse(_validation_error(err).body(), status_code=422)

    @app.exception_handler(StarletteHTTPException)
    async def http_error(request: Request, err: StarletteHTTPException):
        if err.status_code == 400:  # a body FastAPI could not parse (not UTF-8 JSON)
            error = RequestError(
                422,
                "(body)",
                f"body: not JSON ({err.detail}); allowed: a JSON body",
                allowed="a JSON body",
            )
            return JSONResponse(error.body(), status_code=422)
        error = RequestError(err.status_code, "(url)", f"{request.url.path}: {err.detail}")
        return JSONResponse(error.body(), status_code=err.status_code, headers=err.headers)

    @app.post(
        "/sessions",
        status_code=201,
        response_model=SessionInfo,
        operation_id="create_session",
        responses={
            201: {"description": "made; building goes on (see status)", "links": _LINKS},
            **_responses(429),
        },
    )
    async def create_session(
        body: Annotated[SessionCreate, Body(openapi_examples=_SESSION_EXAMPLES)],
        response: Response,
    ) -> dict:
        """Make a session, a pair's or a team's (`humans`, `robots`): the scenario and
        allocator are checked as an experiment file's; building (compiling, learning)
        starts now, and its progress is the session's `status`."""
        if service.store.count() >= settings.max_sessions:
            raise RequestError(
                429,
                "(sessions)",
                f"sessions: {settings.max_sessions} kept already; allowed: at most "
                f"{settings.max_sessions} (DELETE one, or serve with --max-sessions)",
                allowed=f"at most {settings.max_sessions} sessions",
            )
        raw = body.model_dump()
        request = await anyio.to_thread.run_sync(check_request, raw, settings.modules)
        session_id = uuid.uuid4().hex
        created = datetime.now(UTC).isoformat(timespec="milliseconds")
        session = Session(session_id, request, created, runner=service.pool.runner(session_id))
        service.store.add(session_id, created, raw, session.snapshot())
        service.sessions[session_id] = session
        response.headers["Location"] = f"/sessions/{session_id}"
        return _info(session)

    @app.get(
        "/sessions",
        response_model=SessionList,
        operation_id="list_sessions",
        responses={401: _ERRORS[401]},
    )
    async def list_sessions() -> dict:
        """Every session kept (rebuilt first where this process has not got it)."""
        found = []
        for session_id in service.store.ids():
            try:
                found.append(_info(service.session(session_id)))
            except RequestError:
                continue  # deleted meanwhile
        return {"sessions": found}

    @app.get(
        "/sessions/{session_id}",
        response_model=SessionInfo,
        operation_id="get_session",
        responses=_responses(404),
    )
    async def get_session(session_id: str) -> dict:
        """A session's status, configuration and counters (and belief, if it observes)."""
        return _info(service.session(session_id))

    @app.delete(
        "/sessions/{session_id}",
        status_code=204,
        operation_id="delete_session",
        responses=_responses(404),
    )
    async def delete_session(session_id: str) -> Response:
        """End a session: its queued requests are dropped and it is forgotten."""
        session = service.session(session_id)
        service.store.remove(session_id)
        service.sessions.pop(session_id, None)
        session.close()
        return Response(status_code=204)

    @app.post(
        "/sessions/{session_id}/decide",
        response_model=Decision | TeamDecision,
        operation_id="decide",
        responses={
            200: {
                "description": "a pair's decision (Decision) or a team's (TeamDecision)",
                "content": {"application/json": {"examples": _DECISION_EXAMPLES}},
            },
            **_responses(404, 409),
        },
    )
    async def decide(
        session_id: str,
        body: Annotated[DecideRequest, Body(openapi_examples=_DECIDE_EXAMPLES)],
        request: Request,
    ) -> dict:
        """The joint action for a state (a pair's or a team's, as the session is),
        answered within `deadline_ms` of the request's arrival: the allocator's, or, if it
        has not answered by then, Algorithm 1's (`fallback: true`)."""
        arrival = request.scope.get(_ARRIVAL, time.perf_counter())
        session = service.session(session_id)
        if body.deadline_ms > settings.max_deadline_ms:
            raise RequestError(
                422,
                "deadline_ms",
                f"deadline_ms: got {body.deadline_ms!r}; allowed: a number > 0 and at most "
                f"{settings.max_deadline_ms} (the service's max_deadline_ms)",
                allowed=f"a number > 0 and at most {settings.max_deadline_ms}",
                got=body.deadline_ms,
            )
        given = _given(session, body)
        deadline = arrival + body.deadline_ms / 1000.0 - settings.margin_ms / 1000.0
        future = session.submit_decide(given)
        waited = asyncio.wrap_future(future)
        done, _ = await asyncio.wait({waited}, timeout=max(0.0, deadline - time.perf_counter()))
        searched, reason = None, None
        if done:
            try:
                searched = waited.result()
            except Exception as err:  # the allocator failed: the fallback answers
                session.error = f"the allocator failed: {type(err).__name__}: {err}"
                reason = "failed"
        else:
            reason = "building" if session.status == "building" else "deadline"
            if session.status == "failed":
                reason = "failed"
            # A queued search is dropped, a running one ends by itself and is counted
            # then; an observing session's always runs, since its allocator's belief
            # takes the observation inside the decision.
            if not session.observes:
                session.drop(future)
            future.add_done_callback(partial(_count_late, session))
            waited.add_done_callback(_retrieve)  # nobody awaits it any more
        if searched is not None:
            actions = searched.actions
            session.count(decisions=1, searched=1, add=True)
        else:
            actions = session.fallback(given)
            session.count(decisions=1, fallbacks=1, add=True)
        answer = {
            **_joint(session.model, actions),
            "fallback": searched is None,
            "reason": reason,
            "seconds": round(time.perf_counter() - arrival, 6),
            "search_seconds": None if searched is None else round(searched.seconds, 6),
            "deadline_ms": body.deadline_ms,
            "decision": session.counters["decisions"],
            "explanation": None if searched is None else searched.explanation,
        }
        service.save(session)
        return answer

    @app.post(
        "/sessions/{session_id}/observe",
        response_model=ObserveAnswer,
        operation_id="observe",
        responses=_responses(404, 409),
    )
    async def observe(session_id: str, body: ObserveRequest) -> dict:
        """What the robot saw, for a session that plans for a hidden human: the session's
        belief takes it now (refused, with nothing changed, if no type can produce it),
        the allocator at the next decision."""
        session = service.session(session_id)
        if not session.observes:
            raise RequestError(
                409,
                "observation",
                f"observation: session {session_id!r} sees the full state "
                f"({session.request.allocator.name!r} does not observe); allowed: "
                "decide with a state",
                allowed="decide with a state",
            )
        raw = {"observation": body.observation}
        try:
            seen = parse_observation(body.observation, session.model)
            session.observe(seen)
        except RequestError:
            raise
        except ValueError as err:
            raise from_message(422, "observation", str(err), raw) from None
        except Exception as err:
            raise RequestError(
                422, "observation", f"observation: {type(err).__name__}: {err}"
            ) from None
        service.save(session)
        summary = session.belief_summary()
        return {"step": summary["step"], "belief": summary}

    @app.post(
        "/sessions/{session_id}/reset",
        response_model=SessionInfo,
        operation_id="reset_session",
        responses=_responses(404),
    )
    async def reset_session(session_id: str, body: ResetRequest) -> dict:
        """A new trial: the allocator forgets what it kept (tree, table, belief) and is
        reseeded, after the requests before this one."""
        session = service.session(session_id)
        await asyncio.wrap_future(session.submit_reset(body.seed))
        session.count(resets=1, add=True)
        service.save(session)
        return _info(session)

    return app


def _count_late(session: Session, future) -> None:
    """A search answered by the fallback that ran anyway, to its end."""
    if future.cancelled() or future.exception() is not None or future.result() is None:
        return
    session.count(searches_past_deadline=1, add=True)


def _retrieve(future) -> None:
    if not future.cancelled():
        future.exception()


def _joint(model: ConveyorModel, actions: tuple[str, ...]) -> dict:
    """A decision's actions in the session's form: a pair's `robot` and `human`, a team's
    `actions` by agent name (as `taskstream decide` prints them)."""
    if model.is_pair:
        robot, human = actions
        return {"robot": robot, "human": human}
    return {"actions": dict(zip(model.agent_names, actions, strict=True))}


def _given(session: Session, body: DecideRequest):
    """What the allocator decides for: the checked state (a pair's or a team's, as the
    session is), or an observing session's last observation."""
    if session.observes:
        if body.state is not None:
            raise RequestError(
                422,
                "state",
                f"state: session {session.id!r} plans for a hidden human and decides for "
                "its last observation; allowed: no state (POST .../observe first)",
                allowed="no state",
                got=body.state,
            )
        if session.pending is None:
            raise RequestError(
                409,
                "state",
                "state: no observation since the last decision; allowed: POST "
                f"/sessions/{session.id}/observe first",
                allowed="an observation first",
            )
        return session.pending
    if body.state is None:
        raise RequestError(
            422,
            "state",
            "state: missing; allowed: a state (the JSON of docs/scenario.md)",
            allowed="a state (the JSON of docs/scenario.md)",
        )
    try:
        return session.model.state_from_dict(body.state)
    except ValueError as err:
        raise from_message(422, "state", str(err), {"state": body.state}) from None
    except Exception as err:  # a shape the checks did not expect: still the caller's
        raise RequestError(
            422, "state", f"state: {type(err).__name__}: {err}", got=body.state
        ) from None


def create_app_from_env() -> FastAPI:
    """uvicorn's factory (`--factory`): the settings from TASKSTREAM_* variables."""
    return create_app(ServiceSettings.from_env())
