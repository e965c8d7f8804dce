"""Run folders as the source of truth: find them, recover the ones a kill left behind, and
fill the index from them (`bench reindex`), the local SQLite file or a shared archive.

A folder whose results.json says RUNNING while no process holds its lock was left by a run
that died (SIGKILL, power loss). Recovering it turns its signal stream into signals.parquet
(every row up to the last flush), writes signals.rrd again from those rows, marks the record
INCOMPLETE with the reason, and writes the report of what it holds.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from bench import index
from bench.archive import ArchiveLocation, archive_location
from bench.run_folder import RunFolder, write_atomic
from bench.run_record import Outcome, RunRecord

log = logging.getLogger(__name__)

INCOMPLETE_REASON = ("the run's process ended before the run finished (killed or power "
                     "lost); signals up to the last flush")


@dataclass(frozen=True)
class FolderRun:
    """A run folder and the record its results.json holds (outcome as it stands now);
    `stale` when the file says RUNNING but its process is gone (recover() finishes it)."""

    folder: RunFolder
    record: RunRecord
    stale: bool = False


def _read(folder: RunFolder) -> tuple[RunRecord, bool]:
    """The folder's record, and whether it is stale (RUNNING, its process gone): then it
    reads as INCOMPLETE."""
    record = RunRecord.from_json(folder.results.read_text(encoding="utf-8"))
    stale = record.outcome is Outcome.RUNNING and not folder.process_alive()
    if stale:
        record.outcome = Outcome.INCOMPLETE
        record.reason = record.reason or INCOMPLETE_REASON
    return record, stale


def read_record(folder: RunFolder) -> RunRecord:
    """The folder's record; a RUNNING one whose process is gone reads as INCOMPLETE."""
    return _read(folder)[0]


def run_folders(out_dir: Path) -> list[FolderRun]:
    """Every run folder under `out_dir` (a folder with a readable results.json), by name."""
    runs: list[FolderRun] = []
    if not out_dir.is_dir():
        return runs
    for path in sorted(p for p in out_dir.iterdir() if p.is_dir()):
        folder = RunFolder(path.resolve())
        if not folder.results.is_file():
            continue
        try:
            runs.append(FolderRun(folder, *_read(folder)))
        except (OSError, ValueError, KeyError, TypeError) as error:
            log.warning("%s: results.json unreadable: %s", path, error)
    return runs


def recover(folder: RunFolder) -> RunRecord:
    """Finish a folder left by a dead run (see the module docstring); returns its record."""
    from bench.live_view import rebuild_recording
    from bench.report import render_files
    from bench.signal_recorder import finish_signals, read_signals

    record, stale = _read(folder)
    if not stale:
        return record
    if folder.signal_stream.exists():
        finish_signals(folder.signal_stream, folder.signals)
    rows = 0
    if folder.signals.exists():
        table = read_signals(folder.path)
        rows = len(table)
        rebuild_recording(table, folder.recording, record.run_id)
    record.reason = f"{INCOMPLETE_REASON} ({rows} rows)"
    record.finished_utc = record.finished_utc or datetime.fromtimestamp(
        folder.results.stat().st_mtime, UTC).isoformat()
    write_atomic(folder.results, record.to_json())
    with folder.log.open("a", encoding="utf-8") as run_log:
        run_log.write(f"{time.strftime('%Y-%m-%d %H:%M:%S')} WARNING bench.recovery: "
                      f"recovered as INCOMPLETE: {record.reason}\n")
    folder.lock.unlink(missing_ok=True)
    render_files(folder, record, [], "This run did not finish: the report shows what its "
                                     "folder holds.")
    return record


def _set_aside(location: ArchiveLocation) -> Path | None:
    """Move an unreadable SQLite index file out of the way; returns where it went."""
    if location.kind != "sqlite":
        return None
    path = location.path
    if path.is_dir():
        raise index.IndexUnavailableError(f"{path} is a folder, not an index file: remove or "
                                     "rename it, then `bench reindex` again")
    if not path.exists():
        return None
    try:
        index.list_runs(path.parent, str(path))
        return None
    except index.IndexUnavailableError as error:
        if "locked" in str(error):
            raise
    aside = path.with_name(f"{path.name}.unreadable-{time.strftime('%Y%m%d-%H%M%S')}")
    path.replace(aside)
    return aside


@dataclass(frozen=True)
class Reindexed:
    """What `reindex` did: runs indexed, folders recovered, where a bad index went."""

    indexed: int
    recovered: tuple[str, ...]
    set_aside: Path | None


def reindex(out_dir: Path, index_location: str | None = None) -> Reindexed:
    """Recover dead runs' folders and fill the index (OUT/index.sqlite, or where
    `index_location`, else the user config, says) from every run folder."""
    runs = run_folders(out_dir)
    recovered = []
    records = []
    for run in runs:
        record = run.record
        if run.stale:
            record = recover(run.folder)
            recovered.append(record.run_id)
        records.append((record, run.folder.path))
    location = archive_location(out_dir, index_location)
    aside = _set_aside(location)
    count = index.add_runs(out_dir, records, location.target) if records or aside else 0
    return Reindexed(count, tuple(recovered), aside)
