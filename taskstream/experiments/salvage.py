"""What a damaged results file still holds, copied into a new one.

The damaged file is only read: its bytes (and its WAL journal's) are copied to a
private folder, and the copy is read. Trials are read one row id at a time, so a
damaged page costs the rows on it and not the rest; the copy is an ordinary results
file, and running the experiment on it runs the lost trials again.
"""

from __future__ import annotations

import json
import shutil
import sqlite3
import tempfile
from dataclasses import dataclass
from pathlib import Path

from .store import COLUMNS, ResultStore, StoreError

#: The columns a trial row cannot do without (NOT NULL in the store), and its JSON ones.
REQUIRED = tuple(name for name, kind in COLUMNS.items() if "NOT NULL" in kind)
JSON_COLUMNS = ("allocator_options", "scenario_config", "human", "deliveries", "hidden_prior",
                "true_type_belief")  # fmt: skip


@dataclass(frozen=True)
class Salvage:
    """What a salvage copied (trials and exact solutions), and the trials it could not
    read (None: the file no longer says how many it held)."""

    trials: int
    exact: int
    unreadable: int | None


def salvage(damaged: str | Path, out: str | Path) -> Salvage:
    """Copy every readable trial and exact solution of `damaged` into the new file `out`."""
    damaged, out = Path(damaged), Path(out)
    if out.exists():
        raise StoreError(f"{out} exists", "name a new file for the copy (--out)")
    if not damaged.is_file():
        raise StoreError(f"{damaged}: no such file", "name the damaged results file")
    with tempfile.TemporaryDirectory(prefix="taskstream-salvage-") as work:
        source = _open(damaged, Path(work))
        try:
            return _copy(source, damaged, out)
        finally:
            source.close()


def _copy(source: sqlite3.Connection, damaged: Path, out: Path) -> Salvage:
    trials = exact = 0
    with ResultStore(out) as store:
        for row in _rows(source, "trials", damaged):
            if _whole(row):
                trials += store.add(row)
        for row in _rows(source, "exact", damaged):
            if row.get("experiment") is not None:
                store.db.execute(
                    "INSERT OR REPLACE INTO exact VALUES (?, ?, ?, ?, ?, ?)",
                    [row.get(k) for k in ("experiment", "scenario", "scenario_config",
                                          "arrivals", "exact_values", "seconds")],
                )  # fmt: skip
                store.db.commit()
                exact += 1
    held = _count(source, "trials")
    return Salvage(trials, exact, None if held is None else max(0, held - trials))


def _whole(row: dict) -> bool:
    """Whether a trial row read back is one the store wrote: every column it cannot do
    without, no text run into zeros, its JSON columns JSON."""
    if any(row.get(k) is None for k in REQUIRED):
        return False
    if any(isinstance(v, str) and "\x00" in v for v in row.values()):
        return False
    try:
        for name in JSON_COLUMNS:
            if row.get(name) is not None:
                json.loads(row[name])
    except ValueError:
        return False
    return True


def _count(source: sqlite3.Connection, table: str) -> int | None:
    """How many rows the table held, if its index (or the table) can still count them."""
    try:
        return source.execute(f"SELECT count(*) FROM {table}").fetchone()[0]
    except sqlite3.Error:
        return None


def _open(damaged: Path, work: Path) -> sqlite3.Connection:
    """A private copy of `damaged` (and its WAL journal), readable as far as it goes.

    A file cut short still says in its header how many pages it had, and SQLite then
    refuses all of it; the copy's header says nothing (zero: SQLite counts the pages
    the file has) and a last page cut short is left out; the schema's pointers to
    pages that are gone are not held against the pages that remain."""
    copy = work / "copy.sqlite"
    data = bytearray(damaged.read_bytes())
    if len(data) >= 100 and data[:16] == b"SQLite format 3\x00":
        data[28:32] = bytes(4)
        size = int.from_bytes(data[16:18], "big")
        size = 65536 if size == 1 else size
        del data[max(size, len(data) - len(data) % size) :]  # a page cut short is gone
    copy.write_bytes(bytes(data))
    wal = damaged.with_name(damaged.name + "-wal")
    if wal.is_file():
        shutil.copyfile(wal, work / "copy.sqlite-wal")
    try:
        source = sqlite3.connect(copy)
        source.row_factory = sqlite3.Row
        source.execute("PRAGMA writable_schema = ON")  # a table's pages gone: read the rest
        source.execute("SELECT name FROM sqlite_master").fetchall()
        return source
    except sqlite3.Error as err:
        raise StoreError(
            f"{damaged}: SQLite can read nothing of it ({err})",
            "nothing was copied: run the experiment with a new --results file",
        ) from None


def _rows(source: sqlite3.Connection, table: str, path: Path):
    """Each row of `table` that can be read, by row id."""
    try:
        last = source.execute(f"SELECT max(rowid) FROM {table}").fetchone()[0] or 0
    except sqlite3.OperationalError as err:
        if "no such table" in str(err):
            return
        last = path.stat().st_size // 64  # more row ids than the file can hold rows
    except sqlite3.DatabaseError:
        last = path.stat().st_size // 64
    for rowid in range(1, last + 1):
        try:
            row = source.execute(f"SELECT * FROM {table} WHERE rowid = ?", (rowid,)).fetchone()
        except sqlite3.DatabaseError:
            continue
        if row is not None:
            yield dict(row)
