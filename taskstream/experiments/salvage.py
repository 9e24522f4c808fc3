"""What a damaged results file still holds, copied into a new one.

The damaged file is only read (read-only, with its WAL journal if that can be read).
Trials are read one row id at a time, so a damaged page costs the rows on it and not
the rest; the copy is an ordinary results file, and running the
experiment on it runs the lost trials again.
"""

from __future__ import annotations

import sqlite3
from dataclasses import dataclass
from pathlib import Path

from .store import COLUMNS, ResultStore, StoreError

#: The columns a trial row cannot do without (NOT NULL in the store).
REQUIRED = tuple(name for name, kind in COLUMNS.items() if "NOT NULL" in kind)


@dataclass(frozen=True)
class Salvage:
    """What a salvage copied: trials and exact solutions, and row ids it could not read."""

    trials: int
    exact: int
    unreadable: int


def salvage(damaged: str | Path, out: str | Path) -> Salvage:
    """Copy every readable trial and exact solution of `damaged` into the new file `out`."""
    damaged, out = Path(damaged), Path(out)
    if out.exists():
        raise StoreError(f"{out} exists", "name a new file for the copy (--out)")
    if not damaged.is_file():
        raise StoreError(f"{damaged}: no such file", "name the damaged results file")
    source = _open(damaged)
    trials = exact = unreadable = 0
    try:
        with ResultStore(out) as store:
            for row in _rows(source, "trials", damaged):
                if row is None or any(row.get(k) is None for k in REQUIRED):
                    unreadable += 1
                else:
                    trials += store.add(row)
            for row in _rows(source, "exact", damaged):
                if row is None:
                    unreadable += 1
                elif row.get("experiment") is not None:
                    store.db.execute(
                        "INSERT OR REPLACE INTO exact VALUES (?, ?, ?, ?, ?, ?)",
                        [row.get(k) for k in ("experiment", "scenario", "scenario_config",
                                              "arrivals", "exact_values", "seconds")],
                    )  # fmt: skip
                    store.db.commit()
                    exact += 1
    finally:
        source.close()
    return Salvage(trials, exact, unreadable)


def _open(damaged: Path) -> sqlite3.Connection:
    """`damaged` for reading only: with its WAL journal if it can, else as the file is."""
    uri = damaged.resolve().as_uri()
    error = None
    for mode in ("mode=ro", "immutable=1"):
        try:
            source = sqlite3.connect(f"{uri}?{mode}", uri=True)
            source.row_factory = sqlite3.Row
            source.execute("SELECT name FROM sqlite_master").fetchall()
            return source
        except sqlite3.Error as err:
            error = err
    raise StoreError(
        f"{damaged}: SQLite can read nothing of it ({error})",
        "nothing was copied: run the experiment with a new --results file",
    )


def _rows(source: sqlite3.Connection, table: str, path: Path):
    """Each row of `table` by row id, None for one that cannot be read."""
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
            yield None
            continue
        if row is not None:
            yield dict(row)
