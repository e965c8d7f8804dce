"""The run index: every run with its outcome, metadata and measurements (95 % intervals
included), for `bench runs`, `bench compare` and sweeps; in OUT/index.sqlite by default, or
in a lab's shared PostgreSQL archive (bench.archive says which).

The folders are the source of truth; the index is a cache of them that `reindex` fills.
Writing it never costs a run: a locked (more than `LOCK_TIMEOUT_S`), corrupt, unreachable
or unreadable index raises IndexUnavailableError, which the runtime reports on stderr with
the way to rebuild.

One schema serves both databases (plain SQL both speak; numbers as DOUBLE PRECISION, flags
as INTEGER), versioned in a table `schema_version` and created or migrated by the program
on first use, under a lock (SQLite's write lock, PostgreSQL's advisory lock), so several
stations starting at once create it once. A run is keyed by its run id and start time
(`run_key`): two stations starting the same procedure in the same second keep both runs.
Writes are one transaction per batch; an upsert of the run row first locks that run, so two
writers of the same run (a station and a reindex) leave one complete copy, never a mix.
"""

from __future__ import annotations

import logging
import math
import sqlite3
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any, TextIO

from bench.archive import INDEX_NAME, ArchiveLocation, archive_location
from bench.run_record import MeasurementResult, Outcome, RunMetadata, RunRecord
from protocols.errors import BadInputError

log = logging.getLogger(__name__)

__all__ = ["INDEX_NAME", "IndexUnavailableError", "IndexedRun", "RunFilter", "add_run",
           "add_runs", "archived_records", "list_runs", "run_key", "try_add_run"]

LOCK_TIMEOUT_S = 5.0
"""How long a writer waits for another process's lock on a SQLite index (s)."""
CONNECT_TIMEOUT_S = 5
"""How long a connection to a PostgreSQL archive may take (s)."""
SCHEMA_VERSION = 3
_MIGRATION_LOCK = 0x5354_4946  # PostgreSQL advisory lock id of schema changes ("STIF")

RUN_COLUMNS = ("run_key", "run_id", "started_utc", "finished_utc", "procedure", "bench",
               "outcome", "reason", "folder", "seed", "simulated", "bus", "clock", "dut",
               "operator", "station", "host", "software_version", "git_commit", "sweep")
MEASUREMENT_COLUMNS = ("run_key", "name", "value", "unit", "low", "high", "passed",
                       "interval_low", "interval_high", "limits_source")

_TABLES = (
    "CREATE TABLE schema_version (version INTEGER NOT NULL)",
    "CREATE TABLE runs (run_key TEXT PRIMARY KEY, run_id TEXT NOT NULL, started_utc TEXT,"
    " finished_utc TEXT, procedure TEXT, bench TEXT, outcome TEXT, reason TEXT, folder TEXT,"
    " seed BIGINT, simulated INTEGER, bus TEXT, clock TEXT, dut TEXT, operator TEXT,"
    " station TEXT, host TEXT, software_version TEXT, git_commit TEXT, sweep TEXT)",
    "CREATE TABLE measurements (run_key TEXT NOT NULL REFERENCES runs(run_key) ON DELETE"
    " CASCADE, name TEXT NOT NULL, value DOUBLE PRECISION, unit TEXT, low DOUBLE PRECISION,"
    " high DOUBLE PRECISION, passed INTEGER, interval_low DOUBLE PRECISION,"
    " interval_high DOUBLE PRECISION, limits_source TEXT, PRIMARY KEY (run_key, name))",
    "CREATE INDEX runs_by_sweep ON runs (sweep)",
    "CREATE INDEX runs_by_procedure ON runs (procedure, dut, started_utc)",
)
_FROM_VERSION_2 = (  # SQLite only: the layout of PRAGMA user_version 2 (key: run_id)
    "ALTER TABLE runs RENAME TO runs_v2",
    "ALTER TABLE measurements RENAME TO measurements_v2",
    *_TABLES[1:],
    "INSERT INTO runs (run_key, run_id, started_utc, procedure, bench, outcome, reason,"
    " folder, seed, simulated, bus, dut, operator, station, host, software_version,"
    " git_commit, sweep) SELECT run_id || '@' || started_utc, run_id, started_utc, procedure,"
    " bench, outcome, reason, folder, seed, simulated, bus, dut, operator, station, host,"
    " software_version, git_commit, '' FROM runs_v2",
    "INSERT INTO measurements (run_key, name, value, unit, low, high, passed) SELECT"
    " r.run_id || '@' || r.started_utc, m.name, m.value, m.unit, m.low, m.high, m.passed"
    " FROM measurements_v2 m JOIN runs_v2 r ON r.run_id = m.run_id",
    "DROP TABLE measurements_v2",
    "DROP TABLE runs_v2",
)
_UPSERT_RUN = (f"INSERT INTO runs ({', '.join(RUN_COLUMNS)}) VALUES "
               f"({', '.join('?' * len(RUN_COLUMNS))}) ON CONFLICT (run_key) DO UPDATE SET "
               + ", ".join(f"{c} = excluded.{c}" for c in RUN_COLUMNS[1:]))
_INSERT_MEASUREMENT = (f"INSERT INTO measurements ({', '.join(MEASUREMENT_COLUMNS)}) VALUES "
                       f"({', '.join('?' * len(MEASUREMENT_COLUMNS))})")


class IndexUnavailableError(BadInputError):
    """The index cannot be read or written (locked, corrupt, unreachable, not a file)."""


def run_key(run_id: str, started_utc: str) -> str:
    """The index's key of a run: its id and start time."""
    return f"{run_id}@{started_utc}"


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
    sweep: str = ""
    station: str = ""
    host: str = ""

    @property
    def key(self) -> str:
        """The index key (run id and start time)."""
        return run_key(self.run_id, self.started_utc)


@dataclass(frozen=True)
class RunFilter:
    """What `bench runs` shows: procedure, DUT, outcome, sweep and a start-date range (None:
    any)."""

    procedure: str | None = None
    dut: str | None = None
    outcome: str | None = None
    since: datetime | None = None
    until: datetime | None = None
    sweep: str | None = None

    def matches(self, run: IndexedRun) -> bool:
        """True when `run` passes every set criterion."""
        started = _parse_time(run.started_utc)
        return ((self.procedure is None or run.procedure == self.procedure)
                and (self.dut is None or run.dut == self.dut)
                and (self.outcome is None or run.outcome == self.outcome.upper())
                and (self.sweep is None or run.sweep == self.sweep)
                and (self.since is None or (started is not None and started >= self.since))
                and (self.until is None or (started is not None and started <= self.until)))


def _parse_time(text: str) -> datetime | None:
    try:
        return datetime.fromisoformat(text)
    except ValueError:
        return None


# --- connections -----------------------------------------------------------------------------

def _describe(error: BaseException, location: ArchiveLocation) -> str:
    text = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
    where = location.describe()
    if location.kind == "postgresql":
        return f"archive {where}: {text}"
    path = location.path
    if isinstance(error, sqlite3.OperationalError) and "locked" in text:
        return f"{path} is locked by another process (waited {LOCK_TIMEOUT_S:g} s)"
    if path.is_dir():
        return f"{path} is a folder, not an index file"
    if isinstance(error, sqlite3.DatabaseError):
        return f"{path} is not a readable index ({text})"
    return f"{path}: {text}"


def _database_errors(location: ArchiveLocation) -> tuple[type[BaseException], ...]:
    if location.kind == "sqlite":
        return (sqlite3.Error, OSError)
    import psycopg

    return (psycopg.Error, OSError)


class _Database:
    """One connection to an index: `?` placeholders for both dialects, explicit
    transactions, the schema made current on opening."""

    def __init__(self, location: ArchiveLocation) -> None:
        self.location = location
        if location.kind == "sqlite":
            self.connection: Any = sqlite3.connect(location.path, timeout=LOCK_TIMEOUT_S,
                                                   isolation_level=None)
            self.connection.execute("PRAGMA foreign_keys = ON")
        else:
            import psycopg

            self.connection = psycopg.connect(location.target, autocommit=True,
                                              connect_timeout=CONNECT_TIMEOUT_S)

    def execute(self, sql: str, parameters: Sequence[object] = ()) -> Any:
        """Run one statement (placeholders `?`); its cursor."""
        if self.location.kind == "postgresql":
            sql = sql.replace("?", "%s")
        return self.connection.execute(sql, tuple(parameters))

    def execute_many(self, sql: str, rows: Sequence[Sequence[object]]) -> None:
        """Run one statement for every row."""
        if not rows:
            return
        if self.location.kind == "postgresql":
            sql = sql.replace("?", "%s")
        self.connection.cursor().executemany(sql, [tuple(r) for r in rows])

    @contextmanager
    def transaction(self) -> Iterator[None]:
        """A write transaction: SQLite's write lock at once, PostgreSQL's plain BEGIN."""
        self.execute("BEGIN IMMEDIATE" if self.location.kind == "sqlite" else "BEGIN")
        try:
            yield
        except BaseException:
            self.execute("ROLLBACK")
            raise
        self.execute("COMMIT")

    def close(self) -> None:
        """Close the connection."""
        self.connection.close()

    # --- the schema ---------------------------------------------------------------------

    def _has_table(self, name: str) -> bool:
        if self.location.kind == "sqlite":
            sql = "SELECT count(*) FROM sqlite_master WHERE type = 'table' AND name = ?"
        else:
            sql = ("SELECT count(*) FROM information_schema.tables WHERE table_name = ? AND "
                   "table_schema = current_schema()")
        return bool(self.execute(sql, (name,)).fetchone()[0])

    def version(self) -> int:
        """The schema version (0: empty; 1: a SQLite index older than version 2)."""
        if self._has_table("schema_version"):
            row = self.execute("SELECT max(version) FROM schema_version").fetchone()
            return int(row[0] or 0)
        if self.location.kind == "sqlite":
            version = int(self.execute("PRAGMA user_version").fetchone()[0])
            return version or (1 if self._has_table("runs") else 0)
        return 0

    def make_current(self) -> None:
        """Create or migrate the schema to SCHEMA_VERSION, once, under the lock."""
        if self.version() == SCHEMA_VERSION:
            return
        with self.transaction():
            if self.location.kind == "postgresql":
                self.execute(f"SELECT pg_advisory_xact_lock({_MIGRATION_LOCK})")
            version = self.version()
            if version == SCHEMA_VERSION:
                return
            if version > SCHEMA_VERSION:
                raise IndexUnavailableError(
                    f"{self.location.describe()} has schema version {version}, newer than "
                    f"this StiffBench's {SCHEMA_VERSION}: upgrade StiffBench")
            if version not in (0, 2):
                raise IndexUnavailableError(
                    f"{self.location.describe()} has an older layout (version {version}); "
                    "`bench reindex` rebuilds it")
            for statement in _TABLES[1:] if version == 0 else _FROM_VERSION_2:
                self.execute(statement)
            self.execute(_TABLES[0])
            self.execute("INSERT INTO schema_version (version) VALUES (?)", (SCHEMA_VERSION,))
            if self.location.kind == "sqlite":
                self.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")
        log.info("index %s: schema version %d", self.location.describe(), SCHEMA_VERSION)


@contextmanager
def _opened(location: ArchiveLocation) -> Iterator[_Database]:
    """The index at `location`, schema current; every database error as one line."""
    errors = _database_errors(location)
    database = None
    try:
        database = _Database(location)
        database.make_current()
        yield database
    except errors as error:
        raise IndexUnavailableError(_describe(error, location)) from None
    finally:
        if database is not None:
            with suppress(*errors):
                database.close()


def _exists(location: ArchiveLocation) -> bool:
    """False for a SQLite index not yet written (reading one must not create it)."""
    return location.kind != "sqlite" or location.path.exists()


# --- writing -----------------------------------------------------------------------------------

Row = tuple[object, ...]


def _finite(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else value


def _rows(record: RunRecord, folder: Path) -> tuple[Row, list[Row]]:
    meta = record.metadata
    key = run_key(record.run_id, record.started_utc)
    run: Row = (key, record.run_id, record.started_utc, record.finished_utc, record.procedure,
                record.bench, str(record.outcome), record.reason, str(folder.resolve()),
                record.seed, int(record.simulated), record.bus, record.clock, meta.dut,
                meta.operator, meta.station, meta.host, record.software_version,
                meta.git_commit, meta.sweep)
    measurements: list[Row] = [
        (key, name, _finite(m.value), m.unit, m.low, m.high,
         None if m.passed is None else int(m.passed),
         None if m.interval95 is None else _finite(m.interval95[0]),
         None if m.interval95 is None else _finite(m.interval95[1]), m.limits_source)
        for name, m in record.measurements.items()]
    return run, measurements


def add_runs(out_dir: Path, runs: Iterable[tuple[RunRecord, Path]],
             index: str | None = None) -> int:
    """Insert (or replace) runs (record, folder) in one transaction; returns how many.

    `index`: where (bench.archive.archive_location); None: the user config's or OUT's.
    """
    location = archive_location(out_dir, index)
    count = 0
    with _opened(location) as db, db.transaction():
        for record, folder in runs:
            run, measurements = _rows(record, folder)
            db.execute(_UPSERT_RUN, run)
            db.execute("DELETE FROM measurements WHERE run_key = ?", (run[0],))
            db.execute_many(_INSERT_MEASUREMENT, measurements)
            count += 1
    return count


def add_run(out_dir: Path, record: RunRecord, folder: Path, index: str | None = None) -> None:
    """Insert (or replace) the run of `record`, stored in `folder`."""
    add_runs(out_dir, [(record, folder)], index)


def try_add_run(out_dir: Path, record: RunRecord, folder: Path, stderr: TextIO,
                index: str | None = None) -> bool:
    """add_run; when the index is unavailable, log it and say on `stderr` how to reindex."""
    try:
        add_run(out_dir, record, folder, index)
    except IndexUnavailableError as error:
        log.error("run not indexed: %s", error)
        print(f"bench: warning: run {record.run_id} not indexed: {error}; the run folder "
              f"holds everything, `bench reindex --out {out_dir}` rebuilds the index",
              file=stderr)
        return False
    return True


# --- reading -----------------------------------------------------------------------------------

def list_runs(out_dir: Path, index: str | None = None, *, sweep: str | None = None
              ) -> list[IndexedRun]:
    """Every indexed run (of `sweep` only, when given), oldest first (none when there is
    no SQLite index yet)."""
    location = archive_location(out_dir, index)
    if not _exists(location):
        return []
    where, parameters = ("WHERE r.sweep = ? ", (sweep,)) if sweep is not None else ("", ())
    with _opened(location) as db:
        rows = db.execute(
            "SELECT r.run_id, r.started_utc, r.procedure, r.bench, r.outcome, r.reason,"
            " r.folder, r.dut, r.operator, COALESCE(SUM(m.passed), 0), COUNT(m.passed),"
            " r.sweep, r.station, r.host FROM runs r LEFT JOIN measurements m ON"
            f" m.run_key = r.run_key {where}GROUP BY r.run_key"
            " ORDER BY r.started_utc, r.run_id", parameters).fetchall()
    return [_indexed_run(row) for row in rows]


def _indexed_run(row: Sequence[Any]) -> IndexedRun:
    text = ["" if v is None else str(v) for v in row]
    return IndexedRun(text[0], text[1], text[2], text[3], text[4], text[5], text[6], text[7],
                      text[8], int(row[9]), int(row[10]), text[11], text[12], text[13])


def archived_records(out_dir: Path, index: str | None = None, *, run_id: str | None = None,
                     procedure: str | None = None, outcome: str | None = None
                     ) -> list[tuple[RunRecord, str]]:
    """Runs as the index holds them (record and folder), oldest first, for runs whose
    folder is on another station: measurements with intervals and limits, metadata; no
    fits, statistics or truth."""
    location = archive_location(out_dir, index)
    if not _exists(location):
        return []
    conditions = [(c, v) for c, v in (("run_id", run_id), ("procedure", procedure),
                                      ("outcome", outcome)) if v is not None]
    where = ("WHERE " + " AND ".join(f"{c} = ?" for c, _ in conditions)) if conditions else ""
    with _opened(location) as db:
        runs = db.execute(f"SELECT {', '.join(RUN_COLUMNS)} FROM runs {where} ORDER BY "
                          "started_utc, run_id", [v for _, v in conditions]).fetchall()
        found = []
        for row in runs:
            fields = dict(zip(RUN_COLUMNS, row, strict=True))
            measured = db.execute(f"SELECT {', '.join(MEASUREMENT_COLUMNS)} FROM measurements"
                                  " WHERE run_key = ?", (fields["run_key"],)).fetchall()
            found.append((_record(fields, measured), str(fields["folder"] or "")))
    return found


def _record(fields: dict[str, Any], measured: Sequence[Sequence[Any]]) -> RunRecord:
    def text(name: str) -> str:
        return str(fields[name] or "")

    measurements = {}
    for row in measured:
        m = dict(zip(MEASUREMENT_COLUMNS, row, strict=True))
        interval = (None if m["interval_low"] is None or m["interval_high"] is None
                    else (float(m["interval_low"]), float(m["interval_high"])))
        measurements[m["name"]] = MeasurementResult(
            math.nan if m["value"] is None else float(m["value"]), m["unit"] or "", m["low"],
            m["high"], None if m["passed"] is None else bool(m["passed"]), interval,
            m["limits_source"] or "procedure")
    return RunRecord(
        run_id=text("run_id"), procedure=text("procedure"), bench=text("bench"),
        started_utc=text("started_utc"), seed=int(fields["seed"] or 0),
        simulated=bool(fields["simulated"]), software_version=text("software_version"),
        bus=text("bus"), clock=text("clock"), finished_utc=text("finished_utc"),
        metadata=RunMetadata(dut=text("dut"), operator=text("operator"),
                             station=text("station"), host=text("host"),
                             git_commit=text("git_commit"), sweep=text("sweep")),
        outcome=Outcome(fields["outcome"] or Outcome.INCOMPLETE), reason=text("reason"),
        measurements=measurements)
