"""The folder a run leaves: OUT/YYYYmmdd-HHMMSS-PROCEDURE[-n]/ and the names of its files.

The folder is the run's source of truth: the index (OUT/index.sqlite) can always be rebuilt
from the folders (`bench reindex`). Files that are replaced while the run goes (results.json)
are written atomically: a reader, or a run killed half-way, sees the old or the new text,
never a mix. While the run's process lives it holds an exclusive lock on `running.lock`; a
folder whose results.json still says RUNNING and whose lock nobody holds is INCOMPLETE.
"""

from __future__ import annotations

import errno
import fcntl
import os
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import IO

from protocols.errors import RunAbortedError

DISK_FULL_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT})


class DiskFullError(RunAbortedError):
    """No space left (or quota exceeded) where the run writes: the run is aborted, not bad
    input; the message names the folder and the free space there."""

    @classmethod
    def of(cls, error: OSError, where: Path) -> DiskFullError:
        """The one-line error for `error` while writing under `where`."""
        try:
            stats = os.statvfs(where if where.exists() else where.parent)
            free = f", {stats.f_bavail * stats.f_frsize / 1e6:.1f} MB free there"
        except OSError:
            free = ""
        return cls(f"disk full writing {where} ({os.strerror(error.errno or errno.ENOSPC)}"
                   f"{free})")


def is_disk_full(error: BaseException) -> bool:
    """True for an OSError saying the disk (or quota) is full."""
    return isinstance(error, OSError) and error.errno in DISK_FULL_ERRNOS


def write_atomic(path: Path, text: str) -> None:
    """Replace `path` with `text` atomically (a temporary file beside it, then rename)."""
    temporary = path.with_name(f".{path.name}.tmp")
    with temporary.open("w", encoding="utf-8") as file:
        file.write(text)
        file.flush()
        os.fsync(file.fileno())
    os.replace(temporary, path)


@dataclass(frozen=True)
class RunFolder:
    """One run's folder; its name is the run id."""

    path: Path

    @classmethod
    def create(cls, out_dir: Path, procedure: str, started: datetime) -> RunFolder:
        """Make a new folder for `procedure` started at `started`, with -2, -3 ... on a clash."""
        out_dir.mkdir(parents=True, exist_ok=True)
        stem = f"{started:%Y%m%d-%H%M%S}-{procedure}"
        for n in range(1, 1000):
            path = out_dir / (stem if n == 1 else f"{stem}-{n}")
            try:
                path.mkdir()
            except FileExistsError:
                continue
            return cls(path.resolve())
        raise FileExistsError(f"{out_dir}: no free run folder name for {stem}")

    @property
    def run_id(self) -> str:
        """The folder name."""
        return self.path.name

    @property
    def config(self) -> Path:
        """The effective configuration (TOML)."""
        return self.path / "config.toml"

    @property
    def results(self) -> Path:
        """Outcome, measurements, fits, statistics, sim truth (JSON, replaced atomically)."""
        return self.path / "results.json"

    @property
    def signals(self) -> Path:
        """Decoded signals, one row per recorded cycle (Parquet, written when the run ends)."""
        return self.path / "signals.parquet"

    @property
    def signal_stream(self) -> Path:
        """The signals while the run goes: an Arrow IPC stream, one batch per flush; turned
        into signals.parquet at the end (or by `bench reindex` after a kill)."""
        return self.path / "signals.arrows"

    @property
    def trace(self) -> Path:
        """Every CAN frame sent and received (Vector ASC, python-can's writer)."""
        return self.path / "trace.asc"

    @property
    def recording(self) -> Path:
        """The signals on the bench's time axis for the rerun viewer."""
        return self.path / "signals.rrd"

    @property
    def report(self) -> Path:
        """The characterisation report (self-contained HTML)."""
        return self.path / "report.html"

    @property
    def report_pdf(self) -> Path:
        """The same report as PDF."""
        return self.path / "report.pdf"

    @property
    def log(self) -> Path:
        """The run's log."""
        return self.path / "run.log"

    @property
    def dbc(self) -> Path:
        """The PDO mapping of the run as a CAN database (DBC) for vendor trace tools."""
        return self.path / "pdo_mapping.dbc"

    @property
    def dictionaries(self) -> Path:
        """Folder of the object dictionaries (EDS/DCF) the nodes were driven with."""
        return self.path / "dictionaries"

    @property
    def lock(self) -> Path:
        """Held by the run's process while it lives."""
        return self.path / "running.lock"

    def hold_lock(self) -> IO[str]:
        """Take the run's lock (kept until the returned file is closed or the process dies)."""
        handle = self.lock.open("w", encoding="utf-8")
        fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        handle.write(f"{os.getpid()}\n")
        handle.flush()
        return handle

    def release_lock(self, handle: IO[str]) -> None:
        """Give the lock back and remove its file."""
        self.lock.unlink(missing_ok=True)
        handle.close()

    def process_alive(self) -> bool:
        """True while some process holds the run's lock (the run is still going)."""
        try:
            handle = self.lock.open("r", encoding="utf-8")
        except FileNotFoundError:
            return False
        with handle:
            try:
                fcntl.flock(handle.fileno(), fcntl.LOCK_SH | fcntl.LOCK_NB)
            except BlockingIOError:
                return True
            return False
