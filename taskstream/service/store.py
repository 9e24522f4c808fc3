"""The sessions a service has made, kept in SQLite so that a restarted service (or
another worker) answers for the same sessions.

A row keeps what rebuilds the session (its checked request) and its counters; the
allocator itself, its search tree and belief live in memory and start afresh when a
session is rebuilt.
"""

from __future__ import annotations

import json
import sqlite3
import threading
from pathlib import Path

_SCHEMA = """
CREATE TABLE IF NOT EXISTS sessions (
    id TEXT PRIMARY KEY,
    created TEXT NOT NULL,
    request TEXT NOT NULL,
    counters TEXT NOT NULL
)
"""


class SessionStore:
    """One SQLite file (or ":memory:"), one connection behind a lock: the statements are
    short, and WAL lets other processes (workers) read while one writes."""

    def __init__(self, path: str | Path) -> None:
        self.path = str(path)
        if self.path != ":memory:":
            Path(self.path).parent.mkdir(parents=True, exist_ok=True)
        self._lock = threading.Lock()
        self._db = sqlite3.connect(
            self.path, timeout=30, isolation_level=None, check_same_thread=False
        )
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=NORMAL")
        self._db.execute(_SCHEMA)

    def _run(self, sql: str, args: tuple = ()) -> list[tuple]:
        with self._lock:
            cursor = self._db.execute(sql, args)
            rows = cursor.fetchall()
            return rows

    def add(self, session_id: str, created: str, request: dict, counters: dict) -> None:
        """Keep a new session; committed before the service answers 201."""
        self._run(
            "INSERT INTO sessions (id, created, request, counters) VALUES (?, ?, ?, ?)",
            (session_id, created, json.dumps(request), json.dumps(counters)),
        )

    def update_counters(self, session_id: str, counters: dict) -> None:
        self._run(
            "UPDATE sessions SET counters = ? WHERE id = ?", (json.dumps(counters), session_id)
        )

    def remove(self, session_id: str) -> bool:
        with self._lock:
            cursor = self._db.execute("DELETE FROM sessions WHERE id = ?", (session_id,))
            return cursor.rowcount > 0

    def get(self, session_id: str) -> tuple[str, dict, dict] | None:
        """(created, request, counters) of a kept session, or None."""
        rows = self._run(
            "SELECT created, request, counters FROM sessions WHERE id = ?", (session_id,)
        )
        if not rows:
            return None
        created, request, counters = rows[0]
        return created, json.loads(request), json.loads(counters)

    def exists(self, session_id: str) -> bool:
        return bool(self._run("SELECT 1 FROM sessions WHERE id = ?", (session_id,)))

    def ids(self) -> list[str]:
        return [r[0] for r in self._run("SELECT id FROM sessions ORDER BY created, id")]

    def count(self) -> int:
        return self._run("SELECT COUNT(*) FROM sessions")[0][0]

    def close(self) -> None:
        with self._lock:
            self._db.close()
