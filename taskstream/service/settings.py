"""The service's settings: each a flag of `taskstream serve` and an environment variable.

Kept free of FastAPI so that the CLI can list the flags without the `service` extra.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field


def _setting(default, env: str, help: str):
    return field(default=default, metadata={"env": env, "help": help})


@dataclass(frozen=True)
class ServiceSettings:
    """How `taskstream serve` runs; the flags override the environment, which overrides
    the defaults."""

    host: str = _setting("127.0.0.1", "TASKSTREAM_HOST", "address to listen on")
    port: int = _setting(8000, "TASKSTREAM_PORT", "port to listen on")
    workers: int = _setting(
        1,
        "TASKSTREAM_WORKERS",
        "worker processes; each keeps its own copy of a session's allocator (its tree and "
        "belief), so a session's order is kept only with 1",
    )
    search_processes: int = _setting(
        os.cpu_count() or 1,
        "TASKSTREAM_SEARCH_PROCESSES",
        "processes the sessions' searches run in (sessions spread over them); 0: threads "
        "of the service's own process, which share its GIL with the answers",
    )
    store: str = _setting(
        "taskstream-sessions.sqlite",
        "TASKSTREAM_STORE",
        "the SQLite file that keeps the sessions across restarts",
    )
    token: str | None = _setting(
        None,
        "TASKSTREAM_TOKEN",
        "an API token: with it, every request needs 'Authorization: Bearer TOKEN' (else 401)",
    )
    max_sessions: int = _setting(64, "TASKSTREAM_MAX_SESSIONS", "sessions kept at once")
    max_body_bytes: int = _setting(
        1_048_576, "TASKSTREAM_MAX_BODY_BYTES", "largest request body (else 413)"
    )
    max_deadline_ms: float = _setting(
        60_000.0, "TASKSTREAM_MAX_DEADLINE_MS", "longest deadline a decision may name"
    )
    import_paths: str = _setting(
        "",
        "TASKSTREAM_IMPORT_PATHS",
        "comma-separated module prefixes whose classes a session may name as its "
        "allocator ('package.module:Class'); none by default, since importing runs code",
    )
    margin_ms: float = _setting(
        2.0,
        "TASKSTREAM_MARGIN_MS",
        "the fallback answers this long before the deadline, so that it is never late",
    )

    def __post_init__(self) -> None:
        for name in ("port", "workers", "max_sessions", "max_body_bytes"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ValueError(f"{name}: got {value!r}; allowed: an integer >= 1")
        procs = self.search_processes
        if not isinstance(procs, int) or isinstance(procs, bool) or procs < 0:
            raise ValueError(f"search_processes: got {procs!r}; allowed: an integer >= 0")
        if not self.max_deadline_ms > 0:
            raise ValueError(f"max_deadline_ms: got {self.max_deadline_ms!r}; allowed: > 0")
        if not 0 <= self.margin_ms < self.max_deadline_ms:
            raise ValueError(
                f"margin_ms: got {self.margin_ms!r}; allowed: from 0 to below max_deadline_ms"
            )

    @property
    def modules(self) -> tuple[str, ...]:
        """The module prefixes of `import_paths`."""
        return tuple(m.strip() for m in self.import_paths.split(",") if m.strip())

    @classmethod
    def from_env(cls, environ=None, **overrides) -> ServiceSettings:
        """The settings from the environment (TASKSTREAM_*), then `overrides`."""
        environ = os.environ if environ is None else environ
        values = {}
        for f in dataclasses.fields(cls):
            text = environ.get(f.metadata["env"])
            if text is not None and text != "":
                values[f.name] = _parse(f, text)
        values.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**values)

    def to_env(self) -> dict[str, str]:
        """The environment that gives these settings (for uvicorn's worker processes)."""
        out = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if value is not None and value != "":
                out[f.metadata["env"]] = str(value)
        return out


def _parse(f: dataclasses.Field, text: str):
    kind = {int: int, float: float}.get(type(f.default), str)
    try:
        return kind(text)
    except ValueError:
        what = "an integer" if kind is int else "a number"
        raise ValueError(f"{f.metadata['env']}: got {text!r}; allowed: {what}") from None
