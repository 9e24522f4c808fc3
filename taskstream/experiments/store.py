"""The results store: one SQLite row per finished trial, written the moment it arrives.

A trial is keyed by (experiment, scenario, allocator label, trial index); the key
is the primary key, so a trial is never stored twice, and a run resumed on the
same database skips every key already there. Each row is committed on its own
(WAL journal), so a run killed at any point loses at most the trials in flight.

Runs that share a file take turns by claims: a run claims a trial before running it
(`claim`), and leaves alone the trials another live run has claimed (a run whose
process is gone has no claims). Every fault of the file (damaged, not a database,
full, read-only, locked) is a `StoreError` whose text is one line: the file, what
went wrong and what to do. A damaged file is only ever read, never repaired here
(`salvage.py` copies what it still holds into a new file).
"""

from __future__ import annotations

import csv
import datetime
import json
import os
import platform
import sqlite3
from collections.abc import Iterable
from contextlib import contextmanager, suppress
from dataclasses import fields
from pathlib import Path

from ..episode import TrialRecord

KEY_COLUMNS = ("experiment", "scenario", "allocator", "trial")

#: Every column of a row, with its SQLite type. Metrics follow TrialRecord.metrics().
COLUMNS: dict[str, str] = {
    "experiment": "TEXT NOT NULL",
    "scenario": "TEXT NOT NULL",
    "allocator": "TEXT NOT NULL",
    "trial": "INTEGER NOT NULL",
    "allocator_name": "TEXT NOT NULL",
    "allocator_options": "TEXT NOT NULL",
    "allocator_preset": "TEXT",
    "paper": "TEXT",
    "published": "TEXT",
    "n": "INTEGER NOT NULL",
    "scenario_config": "TEXT NOT NULL",
    "arrivals": "TEXT NOT NULL",
    "human": "TEXT",
    "seed": "INTEGER NOT NULL",
    **{
        f.name: ("REAL" if f.type in ("float", float) else "INTEGER")
        for f in fields(TrialRecord)
        if f.name
        not in ("trace", "deliveries", "seed", "true_type_belief", "prior_of_true_type", "agents")
    },
    "rests": "INTEGER",
    "deliveries": "TEXT",
    "agents": "TEXT",  # each agent's share (TrialRecord.agents) as a JSON list of objects
    "hidden_type": "INTEGER",  # the hidden human's type: its index in the scenario's prior
    "hidden_prior": "TEXT",  # that prior (TraitPrior.to_spec), to replay the trial with
    "prior_of_true_type": "REAL",
    "true_type_belief": "TEXT",
    "wall_seconds": "REAL",
    "version": "TEXT",
    "host": "TEXT",
    "finished_at": "TEXT",
}

METRICS = tuple(
    name
    for name in COLUMNS
    if name
    in (
        "total_reward",
        "packed",
        "packed_before_last",
        "missed",
        "arrived",
        "collisions",
        "human_failures",
        "human_rests",
        "robot_rests",
        "rests",
        "decision_seconds",
        "wall_seconds",
    )
)


class ResultsMismatchError(ValueError):
    """The database holds trials under the same key but run with other settings."""


class StoreError(Exception):
    """A fault of a results file: `problem` (the file, what went wrong) and `remedy`
    (what to do), one line together."""

    def __init__(self, problem: str, remedy: str) -> None:
        super().__init__(f"{problem}; {remedy}")
        self.problem, self.remedy = problem, remedy


#: Seconds a write waits for another process's write to end before it is a fault.
LOCK_SECONDS = 30.0


def recover_hint(path: Path) -> str:
    return (
        f"it was left as it is: copy what it still holds into a new file with "
        f"'taskstream experiment recover {path}' (or 'sqlite3 {path} .recover'), then "
        "run with --results NEW"
    )


def fault(path: Path, err: BaseException, *, writing: bool = True) -> StoreError:
    """The one-line StoreError of an SQLite or OS error met on `path`."""
    text = getattr(err, "strerror", None) or str(err)
    low = text.lower()
    errno = getattr(err, "errno", None)
    if "not a database" in low:
        return StoreError(
            f"{path} is not a database ({text})",
            f"it was left as it is: use another --results path (if it was a results file, "
            f"'taskstream experiment recover {path}' copies what it still holds)",
        )
    if "malformed" in low or "corrupt" in low:
        return StoreError(f"{path} is damaged ({text})", recover_hint(path))
    if "full" in low or errno == 28:
        return StoreError(
            f"{path}: the disk is full ({text})",
            "every trial stored before is kept: free space (or move the file) and run the "
            "same command again to resume",
        )
    if "locked" in low or "busy" in low:
        return StoreError(
            f"{path} is locked by another process ({text}, waited {LOCK_SECONDS:.0f} s)",
            "wait for it to end, or use another --results file",
        )
    if "readonly" in low or "read-only" in low or errno in (13, 30) or "permission" in low:
        return StoreError(
            f"{path} cannot be {'written' if writing else 'read'} ({text})",
            "make it (and its folder) writable, or use another --results path",
        )
    if errno in (17, 20):  # a file where a folder of the path should be
        return StoreError(
            f"{path}: its folder cannot be made ({text}: {getattr(err, 'filename', '')})",
            "a file stands in the way: move it, or use another --results path",
        )
    if "unable to open" in low or errno in (2, 21):
        return StoreError(
            f"{path} cannot be opened ({text})",
            "check that its folder exists and is a folder, or use another --results path",
        )
    return StoreError(
        f"{path}: {'writing' if writing else 'reading'} failed ({text})",
        "every trial stored before is kept: check the disk, then run the same command "
        "again to resume",
    )


class ResultStore:
    """An SQLite file of trial rows; open it with `ResultStore(path)`, close it with close().

    `readonly=True` opens an existing file for reading only (a report of a file in a
    read-only place, or of one another run is writing)."""

    def __init__(self, path: str | Path, *, readonly: bool = False) -> None:
        self.path = Path(path)
        self.readonly = readonly
        self.db = None
        try:
            with self._faults():
                if not readonly:
                    self.path.parent.mkdir(parents=True, exist_ok=True)
                self.db = self._connect()
                self._check()
                if not readonly:
                    self._create()
        except StoreError:
            self.close()
            raise

    def _connect(self) -> sqlite3.Connection:
        if not self.readonly:
            db = sqlite3.connect(self.path, timeout=LOCK_SECONDS)
        else:
            uri = self.path.resolve().as_uri()
            try:
                db = sqlite3.connect(f"{uri}?mode=ro", uri=True, timeout=LOCK_SECONDS)
                db.execute("SELECT 1 FROM sqlite_master LIMIT 1").fetchall()
            except sqlite3.OperationalError as err:
                if "unable to open" not in str(err):
                    raise
                # a WAL file in a folder that cannot be written: read the file as it is
                db = sqlite3.connect(f"{uri}?immutable=1", uri=True)
        db.row_factory = sqlite3.Row
        return db

    def _check(self) -> None:
        """Refuse a damaged file, or a database that is not a results file, untouched."""
        problems = [r[0] for r in self.db.execute("PRAGMA quick_check(3)")]
        if problems != ["ok"]:
            raise StoreError(
                f"{self.path} is damaged (SQLite's check: {'; '.join(problems)[:200]})",
                recover_hint(self.path),
            )
        tables = {
            r[0] for r in self.db.execute("SELECT name FROM sqlite_master WHERE type='table'")
        }
        present = (
            {row["name"] for row in self.db.execute("PRAGMA table_info(trials)")}
            if "trials" in tables
            else set()
        )
        if (tables and "trials" not in tables) or (present and not set(KEY_COLUMNS) <= present):
            raise StoreError(
                f"{self.path} is an SQLite database but not a taskstream results file (its "
                f"tables: {', '.join(sorted(tables))})",
                "it was left as it is: use another --results path",
            )
        if self.readonly and not tables:
            raise StoreError(
                f"{self.path} holds no taskstream results (an empty file)",
                "run 'taskstream experiment run' with --results pointing at it first",
            )

    def _create(self) -> None:
        self.db.execute("PRAGMA journal_mode=WAL")
        self.db.execute("PRAGMA synchronous=NORMAL")
        columns = ", ".join(f"{name} {kind}" for name, kind in COLUMNS.items())
        self.db.execute(
            f"CREATE TABLE IF NOT EXISTS trials ({columns}, PRIMARY KEY ({', '.join(KEY_COLUMNS)}))"
        )
        present = {row["name"] for row in self.db.execute("PRAGMA table_info(trials)")}
        for name, kind in COLUMNS.items():  # a database made by an older version
            if name not in present:
                self.db.execute(f"ALTER TABLE trials ADD COLUMN {name} {kind.split()[0]}")
        self.db.execute(
            "CREATE TABLE IF NOT EXISTS exact (experiment TEXT NOT NULL, scenario TEXT NOT NULL, "
            "scenario_config TEXT NOT NULL, arrivals TEXT NOT NULL, exact_values TEXT NOT NULL, "
            "seconds REAL, PRIMARY KEY (experiment, scenario))"
        )
        self.db.execute(
            "CREATE TABLE IF NOT EXISTS runs (id INTEGER PRIMARY KEY, experiment TEXT NOT NULL, "
            "host TEXT, pid INTEGER, process TEXT, started TEXT, ended TEXT)"
        )
        self.db.execute(
            "CREATE TABLE IF NOT EXISTS claims (experiment TEXT NOT NULL, scenario TEXT NOT NULL, "
            "allocator TEXT NOT NULL, trial INTEGER NOT NULL, run INTEGER NOT NULL, "
            "PRIMARY KEY (experiment, scenario, allocator, trial))"
        )
        self.db.commit()

    @contextmanager
    def _faults(self):
        """SQLite's and the OS's errors as one-line StoreErrors naming this file."""
        try:
            yield
        except (sqlite3.Error, OSError) as err:
            if self.db is not None:
                with suppress(sqlite3.Error):
                    self.db.rollback()
            raise fault(self.path, err, writing=not self.readonly) from None

    def __enter__(self) -> ResultStore:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self.db is not None:
            self.db.close()
            self.db = None

    def add(self, row: dict) -> bool:
        """Store one trial; False (and nothing written) if its key is already there."""
        names = [name for name in COLUMNS if name in row]
        with self._faults():
            cursor = self.db.execute(
                f"INSERT OR IGNORE INTO trials ({', '.join(names)}) "
                f"VALUES ({', '.join('?' for _ in names)})",
                [row[name] for name in names],
            )
            self.db.commit()
        return cursor.rowcount == 1

    def finished(self, experiment: str) -> set[tuple[str, str, int]]:
        """(scenario, allocator label, trial) of every stored trial of `experiment`."""
        with self._faults():
            rows = self.db.execute(
                "SELECT scenario, allocator, trial FROM trials WHERE experiment = ?", (experiment,)
            ).fetchall()
        return {(r["scenario"], r["allocator"], r["trial"]) for r in rows}

    def settings(self, experiment: str) -> dict[tuple[str, str, int], dict]:
        """What each stored trial was run with, to check a resumed run against."""
        with self._faults():
            rows = self.db.execute(
                "SELECT scenario, allocator, trial, allocator_name, allocator_options, "
                "scenario_config, arrivals, seed FROM trials WHERE experiment = ?",
                (experiment,),
            ).fetchall()
        return {(r["scenario"], r["allocator"], r["trial"]): dict(r) for r in rows}

    def experiments(self) -> list[str]:
        with self._faults():
            rows = self.db.execute("SELECT DISTINCT experiment FROM trials ORDER BY 1").fetchall()
        return [r[0] for r in rows]

    def rows(self, experiment: str | None = None) -> list[dict]:
        """Every stored row (of one experiment, if given), in key order."""
        where, args = ("WHERE experiment = ?", (experiment,)) if experiment else ("", ())
        order = ", ".join(KEY_COLUMNS)
        with self._faults():
            found = self.db.execute(f"SELECT * FROM trials {where} ORDER BY {order}", args)
            return [dict(r) for r in found.fetchall()]

    def add_exact(
        self,
        experiment: str,
        scenario: str,
        config_json: str,
        arrivals: str,
        values: dict,
        seconds: float,
    ) -> None:
        """Store a scenario's exact values (`taskstream.exact.exact_values`), replacing any."""
        with self._faults():
            self.db.execute(
                "INSERT OR REPLACE INTO exact VALUES (?, ?, ?, ?, ?, ?)",
                (experiment, scenario, config_json, arrivals, json.dumps(values), seconds),
            )
            self.db.commit()

    def exact(self, experiment: str) -> dict[str, dict]:
        """scenario -> {"scenario_config", "arrivals", "exact_values"} of `experiment`."""
        with self._faults():
            if not self._has("exact"):
                return {}
            rows = self.db.execute(
                "SELECT scenario, scenario_config, arrivals, exact_values FROM exact "
                "WHERE experiment = ?",
                (experiment,),
            ).fetchall()
        return {
            r["scenario"]: {
                "scenario_config": r["scenario_config"],
                "arrivals": r["arrivals"],
                "exact_values": json.loads(r["exact_values"]),
            }
            for r in rows
        }

    def count(self) -> int:
        with self._faults():
            return self.db.execute("SELECT COUNT(*) FROM trials").fetchone()[0]

    def _has(self, table: str) -> bool:
        found = self.db.execute(
            "SELECT 1 FROM sqlite_master WHERE type='table' AND name=?", (table,)
        )
        return found.fetchone() is not None

    # Runs sharing the file (module docstring).

    def begin_run(self, experiment: str) -> int:
        """Register this process as a run of `experiment` on the file; its id."""
        pid = os.getpid()
        with self._faults():
            cursor = self.db.execute(
                "INSERT INTO runs (experiment, host, pid, process, started) VALUES (?, ?, ?, ?, ?)",
                (experiment, platform.node(), pid, _process_stamp(pid), _now()),
            )
            self.db.commit()
        return cursor.lastrowid

    def end_run(self, run: int) -> None:
        """Mark the run ended and free its claims of trials it did not store."""
        with self._faults():
            self.db.execute("UPDATE runs SET ended = ? WHERE id = ?", (_now(), run))
            self.db.execute(
                "DELETE FROM claims WHERE run = ? AND NOT EXISTS (SELECT 1 FROM trials t WHERE "
                "t.experiment = claims.experiment AND t.scenario = claims.scenario AND "
                "t.allocator = claims.allocator AND t.trial = claims.trial)",
                (run,),
            )
            self.db.commit()

    def run_info(self, run: int) -> dict:
        with self._faults():
            row = self.db.execute("SELECT * FROM runs WHERE id = ?", (run,)).fetchone()
        return dict(row) if row is not None else {"id": run}

    def runs(self, experiment: str) -> list[dict]:
        """Every run of `experiment` registered on the file, oldest first."""
        with self._faults():
            rows = self.db.execute(
                "SELECT * FROM runs WHERE experiment = ? ORDER BY id", (experiment,)
            ).fetchall()
        return [dict(r) for r in rows]

    def live_runs(self, experiment: str, *, besides: int) -> list[dict]:
        """The other runs of `experiment` whose process is still there."""
        with self._faults():
            rows = self.db.execute(
                "SELECT * FROM runs WHERE experiment = ? AND ended IS NULL AND id != ?",
                (experiment, besides),
            ).fetchall()
        return [dict(r) for r in rows if _alive(dict(r))]

    def claim(self, experiment: str, key: tuple[str, str, int], run: int) -> int | None:
        """Claim a trial for `run`: None if claimed, else who has it: 0 if it is stored, or
        the id of the live run that claimed it."""
        scenario, allocator, trial = key
        where = "experiment = ? AND scenario = ? AND allocator = ? AND trial = ?"
        args = (experiment, scenario, allocator, trial)
        with self._faults():
            self.db.execute("BEGIN IMMEDIATE")
            try:
                if self.db.execute(f"SELECT 1 FROM trials WHERE {where}", args).fetchone():
                    return 0
                held = self.db.execute(
                    "SELECT r.* FROM claims c JOIN runs r ON r.id = c.run WHERE c.experiment = ? "
                    "AND c.scenario = ? AND c.allocator = ? AND c.trial = ?",
                    args,
                ).fetchone()
                if held is not None and held["id"] != run and _alive(dict(held)):
                    return held["id"]
                self.db.execute(
                    "INSERT OR REPLACE INTO claims VALUES (?, ?, ?, ?, ?)", (*args, run)
                )
            finally:
                self.db.commit()
        return None


def _now() -> str:
    return datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")


def _process_stamp(pid: int) -> str:
    """When the process started (Linux: /proc), so a reused pid is not taken for it."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return ""
    return stat.rpartition(")")[2].split()[19]


def _alive(run: dict) -> bool:
    """Whether a registered, unended run's process is still there. WAL needs the runs
    on one machine, so a run registered from another host is taken as gone; so is an
    earlier run of this very process (one that stopped without ending)."""
    pid = run["pid"]
    if run.get("ended") or run.get("host") != platform.node() or pid == os.getpid():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    return not run.get("process") or _process_stamp(pid) in ("", run["process"])


@contextmanager
def _whole(path: str | Path):
    """A partial file beside `path`, renamed to it once written: a full disk or a kill
    leaves no half-written export under the name."""
    path = Path(path)
    partial = path.with_name(path.name + ".partial")
    try:
        yield partial
        os.replace(partial, path)
    except BaseException:
        partial.unlink(missing_ok=True)
        raise


def export_csv(rows: Iterable[dict], path: str | Path) -> None:
    """Write rows as CSV, one column per store column."""
    with _whole(path) as partial, open(partial, "w", newline="", encoding="utf-8") as out:
        writer = csv.DictWriter(out, fieldnames=list(COLUMNS), extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)


def export_parquet(rows: Iterable[dict], path: str | Path) -> None:
    """Write rows as Parquet (needs pyarrow: pip install taskstream[parquet])."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise RuntimeError(
            "export to Parquet needs pyarrow; install it with: pip install 'taskstream[parquet]'"
        ) from None
    rows = list(rows)
    types = {"TEXT": pa.string(), "INTEGER": pa.int64(), "REAL": pa.float64()}
    schema = pa.schema([(name, types[kind.split()[0]]) for name, kind in COLUMNS.items()])
    table = pa.Table.from_pylist([{k: r.get(k) for k in COLUMNS} for r in rows], schema=schema)
    with _whole(path) as partial:
        pq.write_table(table, partial)


def decode_json(text: str | None):
    return json.loads(text) if text else None
