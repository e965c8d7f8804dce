"""The run index: OUT/index.sqlite lists every run with its outcome and measurements."""

from __future__ import annotations

import sqlite3
from dataclasses import dataclass
from pathlib import Path

from bench.run_record import RunRecord

INDEX_NAME = "index.sqlite"

_SCHEMA = """
CREATE TABLE IF NOT EXISTS runs (
    run_id TEXT PRIMARY KEY, started_utc TEXT, procedure TEXT, bench TEXT, outcome TEXT,
    reason TEXT, folder TEXT, seed INTEGER, simulated INTEGER, bus TEXT);
CREATE TABLE IF NOT EXISTS measurements (
    run_id TEXT REFERENCES runs(run_id), name TEXT, value REAL, unit TEXT, low REAL,
    high REAL, passed INTEGER, PRIMARY KEY (run_id, name));
"""


@dataclass(frozen=True)
class IndexedRun:
    """One row of `bench runs`."""

    run_id: str
    started_utc: str
    procedure: str
    bench: str
    outcome: str
    reason: str
    folder: str
    passed: int
    measured: int


def _connect(out_dir: Path) -> sqlite3.Connection:
    connection = sqlite3.connect(out_dir / INDEX_NAME)
    connection.executescript(_SCHEMA)
    return connection


def add_run(out_dir: Path, record: RunRecord, folder: Path) -> None:
    """Insert (or replace) the run of `record`, stored in `folder`."""
    with _connect(out_dir) as db:
        db.execute("DELETE FROM measurements WHERE run_id = ?", (record.run_id,))
        db.execute("INSERT OR REPLACE INTO runs VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                   (record.run_id, record.started_utc, record.procedure, record.bench,
                    str(record.outcome), record.reason, str(folder), record.seed,
                    int(record.simulated), record.bus))
        db.executemany("INSERT INTO measurements VALUES (?, ?, ?, ?, ?, ?, ?)",
                       [(record.run_id, name, m.value, m.unit, m.low, m.high, int(m.passed))
                        for name, m in record.measurements.items()])
    db.close()


def list_runs(out_dir: Path) -> list[IndexedRun]:
    """Every indexed run in `out_dir`, oldest first (none when there is no index yet)."""
    if not (out_dir / INDEX_NAME).exists():
        return []
    with _connect(out_dir) as db:
        rows = db.execute(
            "SELECT r.run_id, r.started_utc, r.procedure, r.bench, r.outcome, r.reason, r.folder,"
            " COALESCE(SUM(m.passed), 0), COUNT(m.name) FROM runs r"
            " LEFT JOIN measurements m ON m.run_id = r.run_id"
            " GROUP BY r.run_id ORDER BY r.started_utc, r.run_id").fetchall()
    db.close()
    return [IndexedRun(*row) for row in rows]
