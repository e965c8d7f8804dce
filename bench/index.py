"""The run index: OUT/index.sqlite lists every run with its outcome, metadata and
measurements, for `bench runs` and `bench compare --against last`.

The folders are the source of truth; the index is a cache of them that `reindex` rebuilds.
Writing it never costs a run: a locked (more than `LOCK_TIMEOUT_S`), corrupt or unreadable
index raises IndexUnavailableError, which the runtime reports on stderr with the way to rebuild.
"""

from __future__ import annotations

import logging
import sqlite3
from collections.abc import Iterable
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import TextIO

from bench.run_record import RunRecord
from protocols.errors import BadInputError

log = logging.getLogger(__name__)

INDEX_NAME = "index.sqlite"
LOCK_TIMEOUT_S = 5.0
"""How long a writer waits for another process's lock on the index (s)."""
SCHEMA_VERSION = 2

_SCHEMA = f"""
CREATE TABLE IF NOT EXISTS runs (
    run_id TEXT PRIMARY KEY, started_utc TEXT, procedure TEXT, bench TEXT, outcome TEXT,
    reason TEXT, folder TEXT, seed INTEGER, simulated INTEGER, bus TEXT, dut TEXT,
    operator TEXT, station TEXT, host TEXT, software_version TEXT, git_commit TEXT);
CREATE TABLE IF NOT EXISTS measurements (
    run_id TEXT REFERENCES runs(run_id), name TEXT, value REAL, unit TEXT, low REAL,
    high REAL, passed INTEGER, PRIMARY KEY (run_id, name));
PRAGMA user_version = {SCHEMA_VERSION};
"""


class IndexUnavailableError(BadInputError):
    """The index cannot be read or written (locked, corrupt, not a file): one line."""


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
    dut: str
    operator: str
    passed: int
    limited: int
    """Measurements that have limits (a measurement without limits is not counted)."""


@dataclass(frozen=True)
class RunFilter:
    """What `bench runs` shows: procedure, DUT, outcome and a start-date range (None: any)."""

    procedure: str | None = None
    dut: str | None = None
    outcome: str | None = None
    since: datetime | None = None
    until: datetime | None = None

    def matches(self, run: IndexedRun) -> bool:
        """True when `run` passes every set criterion."""
        started = _parse_time(run.started_utc)
        return ((self.procedure is None or run.procedure == self.procedure)
                and (self.dut is None or run.dut == self.dut)
                and (self.outcome is None or run.outcome == self.outcome.upper())
                and (self.since is None or (started is not None and started >= self.since))
                and (self.until is None or (started is not None and started <= self.until)))


def _parse_time(text: str) -> datetime | None:
    try:
        return datetime.fromisoformat(text)
    except ValueError:
        return None


def _describe(error: BaseException, path: Path) -> str:
    text = str(error)
    if isinstance(error, sqlite3.OperationalError) and "locked" in text:
        return f"{path} is locked by another process (waited {LOCK_TIMEOUT_S:g} s)"
    if path.is_dir():
        return f"{path} is a folder, not an index file"
    if isinstance(error, sqlite3.DatabaseError):
        return f"{path} is not a readable index ({text})"
    return f"{path}: {text}"


def _connect(out_dir: Path) -> sqlite3.Connection:
    path = out_dir / INDEX_NAME
    try:
        connection = sqlite3.connect(path, timeout=LOCK_TIMEOUT_S)
        version = connection.execute("PRAGMA user_version").fetchone()[0]
        if version not in (0, SCHEMA_VERSION):
            connection.close()
            raise IndexUnavailableError(f"{path} has an older layout (version {version}); "
                                   f"`bench reindex --out {out_dir}` rebuilds it")
        connection.executescript(_SCHEMA)
    except (sqlite3.Error, OSError) as error:
        raise IndexUnavailableError(_describe(error, path)) from None
    return connection


Row = tuple[object, ...]


def _rows(record: RunRecord, folder: Path) -> tuple[Row, list[Row]]:
    meta = record.metadata
    run: Row = (record.run_id, record.started_utc, record.procedure, record.bench,
           str(record.outcome), record.reason, str(folder.resolve()), record.seed,
           int(record.simulated), record.bus, meta.dut, meta.operator, meta.station, meta.host,
           record.software_version, meta.git_commit)
    measurements: list[Row] = [(record.run_id, name, m.value, m.unit, m.low, m.high,
                     None if m.passed is None else int(m.passed))
                    for name, m in record.measurements.items()]
    return run, measurements


def add_runs(out_dir: Path, runs: Iterable[tuple[RunRecord, Path]]) -> int:
    """Insert (or replace) runs (record, folder) in one transaction; returns how many."""
    connection = _connect(out_dir)
    count = 0
    try:
        with connection as db:
            for record, folder in runs:
                run, measurements = _rows(record, folder)
                db.execute("DELETE FROM measurements WHERE run_id = ?", (record.run_id,))
                db.execute(f"INSERT OR REPLACE INTO runs VALUES ({', '.join('?' * len(run))})",
                           run)
                db.executemany("INSERT INTO measurements VALUES (?, ?, ?, ?, ?, ?, ?)",
                               measurements)
                count += 1
    except sqlite3.Error as error:
        raise IndexUnavailableError(_describe(error, out_dir / INDEX_NAME)) from None
    finally:
        connection.close()
    return count


def add_run(out_dir: Path, record: RunRecord, folder: Path) -> None:
    """Insert (or replace) the run of `record`, stored in `folder`."""
    add_runs(out_dir, [(record, folder)])


def try_add_run(out_dir: Path, record: RunRecord, folder: Path, stderr: TextIO) -> bool:
    """add_run; when the index is unavailable, log it and say on `stderr` how to reindex."""
    try:
        add_run(out_dir, record, folder)
    except IndexUnavailableError as error:
        log.error("run not indexed: %s", error)
        print(f"bench: warning: run {record.run_id} not indexed: {error}; the run folder "
              f"holds everything, `bench reindex --out {out_dir}` rebuilds the index",
              file=stderr)
        return False
    return True


def list_runs(out_dir: Path) -> list[IndexedRun]:
    """Every indexed run in `out_dir`, oldest first (none when there is no index yet)."""
    if not (out_dir / INDEX_NAME).exists():
        return []
    connection = _connect(out_dir)
    try:
        rows = connection.execute(
            "SELECT r.run_id, r.started_utc, r.procedure, r.bench, r.outcome, r.reason,"
            " r.folder, r.dut, r.operator, COALESCE(SUM(m.passed), 0),"
            " COUNT(m.passed) FROM runs r LEFT JOIN measurements m ON m.run_id = r.run_id"
            " GROUP BY r.run_id ORDER BY r.started_utc, r.run_id").fetchall()
    except sqlite3.Error as error:
        raise IndexUnavailableError(_describe(error, out_dir / INDEX_NAME)) from None
    finally:
        connection.close()
    return [IndexedRun(*row) for row in rows]
