"""Bad requests as one JSON shape: the field's path, what was given, what is allowed.

The library's checks already word every mistake as `key: got X; allowed: Y` (the CLI
and experiment files print the same lines); `from_message` reads such a line back into
its parts, so the service answers with those very messages instead of new ones.
"""

from __future__ import annotations

import re

_KEY = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(?:\[\d+\])*(?:\.[A-Za-z_][A-Za-z0-9_]*(?:\[\d+\])*)*")
_ALLOWED = re.compile(r"allowed(?: [^:;]*)?: (.*)$")
_MISSING = object()


class RequestError(Exception):
    """A request the service refuses, with the HTTP status and the field at fault."""

    def __init__(
        self,
        status: int,
        path: str,
        message: str,
        *,
        allowed: str | None = None,
        got=_MISSING,
    ) -> None:
        super().__init__(message)
        self.status = status
        self.path = path
        self.message = message
        self.allowed = allowed
        self.got = got

    def body(self) -> dict:
        """The JSON error object (`models.ErrorBody`)."""
        error = {"path": self.path, "message": self.message, "allowed": self.allowed}
        error["got"] = None if self.got is _MISSING else self.got
        return {"error": error}


def join(*parts) -> str:
    """("state", "human", "pos") -> "state.human.pos"; integers become [i]."""
    text = ""
    for part in parts:
        if part in ("", None):
            continue
        if isinstance(part, int):
            text += f"[{part}]"
        else:
            text += f".{part}" if text else str(part)
    return text


def value_at(body, path: str):
    """The value at a dotted path of the request's JSON, or `_MISSING`."""
    value = body
    for name, index in re.findall(r"([^.\[\]]+)|\[(\d+)\]", path):
        try:
            value = value[int(index)] if index else value[name]
        except (KeyError, IndexError, TypeError, ValueError):
            return _MISSING
    return value


def from_message(status: int, prefix: str, message: str, body=None) -> RequestError:
    """A library line `key: got X; allowed: Y` as a RequestError at `prefix.key`, with the
    value the request gave at that path."""
    key, sep, _ = message.partition(": ")
    match = _KEY.match(key) if sep else None
    name = match.group(0) if match else ""
    if name == prefix:  # "state: missing ..." names the part itself
        name = ""
    elif prefix and name.startswith(prefix + "."):  # "observation.belt: ..." already has it
        name = name[len(prefix) + 1 :]
    path = join(prefix, name)
    allowed = _ALLOWED.search(message)
    got = value_at(body, path) if body is not None else _MISSING
    return RequestError(
        status, path, message, allowed=allowed.group(1) if allowed else None, got=got
    )


def unknown_session(session_id: str) -> RequestError:
    return RequestError(
        404,
        "session_id",
        f"session_id: got {session_id!r}; allowed: the id of a session that exists "
        "(POST /sessions makes one)",
        allowed="the id of a session that exists",
        got=session_id,
    )
