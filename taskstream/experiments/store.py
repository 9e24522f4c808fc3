"""The results store: one SQLite row per finished trial, written the moment it arrives.

A trial is keyed by (experiment, scenario, allocator label, trial index); the key
is the primary key, so a trial is never stored twice, and a run resumed on the
same database skips every key already there. Each row is committed on its own
(WAL journal), so a run killed at any point loses at most the trials in flight.
"""

from __future__ import annotations

import csv
import json
import sqlite3
from collections.abc import Iterable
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
        if f.name not in ("trace", "deliveries", "seed", "true_type_belief", "prior_of_true_type")
    },
    "rests": "INTEGER",
    "deliveries": "TEXT",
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


class ResultStore:
    """An SQLite file of trial rows; open it with `ResultStore(path)`, close it with close()."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.db = sqlite3.connect(self.path, timeout=30)
        self.db.row_factory = sqlite3.Row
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
        self.db.commit()

    def __enter__(self) -> ResultStore:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self.db.close()

    def add(self, row: dict) -> bool:
        """Store one trial; False (and nothing written) if its key is already there."""
        names = [name for name in COLUMNS if name in row]
        cursor = self.db.execute(
            f"INSERT OR IGNORE INTO trials ({', '.join(names)}) "
            f"VALUES ({', '.join('?' for _ in names)})",
            [row[name] for name in names],
        )
        self.db.commit()
        return cursor.rowcount == 1

    def finished(self, experiment: str) -> set[tuple[str, str, int]]:
        """(scenario, allocator label, trial) of every stored trial of `experiment`."""
        rows = self.db.execute(
            "SELECT scenario, allocator, trial FROM trials WHERE experiment = ?", (experiment,)
        )
        return {(r["scenario"], r["allocator"], r["trial"]) for r in rows}

    def settings(self, experiment: str) -> dict[tuple[str, str, int], dict]:
        """What each stored trial was run with, to check a resumed run against."""
        rows = self.db.execute(
            "SELECT scenario, allocator, trial, allocator_name, allocator_options, "
            "scenario_config, arrivals, seed FROM trials WHERE experiment = ?",
            (experiment,),
        )
        return {(r["scenario"], r["allocator"], r["trial"]): dict(r) for r in rows}

    def experiments(self) -> list[str]:
        return [r[0] for r in self.db.execute("SELECT DISTINCT experiment FROM trials ORDER BY 1")]

    def rows(self, experiment: str | None = None) -> list[dict]:
        """Every stored row (of one experiment, if given), in key order."""
        where, args = ("WHERE experiment = ?", (experiment,)) if experiment else ("", ())
        order = ", ".join(KEY_COLUMNS)
        return [
            dict(r) for r in self.db.execute(f"SELECT * FROM trials {where} ORDER BY {order}", args)
        ]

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
        self.db.execute(
            "INSERT OR REPLACE INTO exact VALUES (?, ?, ?, ?, ?, ?)",
            (experiment, scenario, config_json, arrivals, json.dumps(values), seconds),
        )
        self.db.commit()

    def exact(self, experiment: str) -> dict[str, dict]:
        """scenario -> {"scenario_config", "arrivals", "exact_values"} of `experiment`."""
        rows = self.db.execute(
            "SELECT scenario, scenario_config, arrivals, exact_values FROM exact "
            "WHERE experiment = ?",
            (experiment,),
        )
        return {
            r["scenario"]: {
                "scenario_config": r["scenario_config"],
                "arrivals": r["arrivals"],
                "exact_values": json.loads(r["exact_values"]),
            }
            for r in rows
        }

    def count(self) -> int:
        return self.db.execute("SELECT COUNT(*) FROM trials").fetchone()[0]


def export_csv(rows: Iterable[dict], path: str | Path) -> None:
    """Write rows as CSV, one column per store column."""
    with open(path, "w", newline="", encoding="utf-8") as out:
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
    pq.write_table(table, path)


def decode_json(text: str | None):
    return json.loads(text) if text else None
