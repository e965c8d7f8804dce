"""The folder a run leaves: OUT/YYYYmmdd-HHMMSS-PROCEDURE[-n]/ and the names of its files."""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime
from pathlib import Path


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
            return cls(path)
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
        """Outcome, measurements, fits, statistics, sim truth (JSON)."""
        return self.path / "results.json"

    @property
    def signals(self) -> Path:
        """Decoded signals, one row per recorded cycle (Parquet)."""
        return self.path / "signals.parquet"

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
    def log(self) -> Path:
        """The run's log."""
        return self.path / "run.log"
