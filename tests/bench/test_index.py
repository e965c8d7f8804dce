"""The SQLite run index and the run folder naming."""

from datetime import datetime
from pathlib import Path

from bench import index
from bench.run_folder import RunFolder
from bench.run_record import MeasurementResult, RunRecord
from procedures.base import Measurement


def make_record(run_id: str, value: float) -> RunRecord:
    record = RunRecord(run_id=run_id, procedure="drive-check", bench="single-drive",
                       started_utc="2026-01-01T00:00:00+00:00", seed=0, simulated=True,
                       software_version="0", bus="in-process", clock="lockstep")
    declared = Measurement("err_rad", "rad", high=1.0)
    record.measurements["err_rad"] = MeasurementResult.take(declared, value)
    record.finish((declared,), None)
    return record


def test_runs_are_listed_with_outcome_and_measurements(tmp_path: Path) -> None:
    assert index.list_runs(tmp_path) == []
    index.add_run(tmp_path, make_record("a", 0.5), tmp_path / "a")
    index.add_run(tmp_path, make_record("b", 2.0), tmp_path / "b")
    index.add_run(tmp_path, make_record("b", 3.0), tmp_path / "b")  # re-indexing replaces
    runs = index.list_runs(tmp_path)
    assert [(r.run_id, r.outcome, r.passed, r.limited) for r in runs] == [
        ("a", "PASS", 1, 1), ("b", "FAIL", 0, 1)]
    assert runs[1].reason == "err_rad outside its limits"


def test_run_folder_names_are_unique(tmp_path: Path) -> None:
    started = datetime(2026, 1, 2, 3, 4, 5)
    first = RunFolder.create(tmp_path, "drive-check", started)
    second = RunFolder.create(tmp_path, "drive-check", started)
    assert first.run_id == "20260102-030405-drive-check"
    assert second.run_id == "20260102-030405-drive-check-2"
    assert second.results.parent == second.path
