"""What a run leaves when it cannot finish normally: SIGKILL, a signal while it writes its
outputs, an index that is locked, corrupt or a folder, a full disk."""

from __future__ import annotations

import errno
import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

import bench.index
import bench.session
from bench.cli import main
from bench.signal_recorder import SignalRecorder, read_signals

ROOT = Path(__file__).resolve().parents[2]
LONG_DRIVE_CHECK = ("--set", "procedure.csp_move_s=10.0", "--set", "procedure.settle_s=5.0")
"""A drive-check of 15 simulated seconds: long enough to be killed in the middle."""


def _bench(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "bench.cli", *args], capture_output=True,
                          text=True, timeout=120, check=False, cwd=ROOT, env=env)


def _environment() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(ROOT),
            "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}


def _wait_for_flushed_rows(out: Path, rows: int, process: subprocess.Popen[str]) -> Path:
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:
        assert process.poll() is None, process.communicate()
        for folder in out.glob("*-drive-check"):
            stream = folder / "signals.arrows"
            if stream.exists() and len(read_signals(folder)) >= rows:
                return folder
        time.sleep(0.05)
    raise AssertionError("no flushed signals within 90 s")


def test_sigkill_leaves_a_readable_incomplete_record_that_reindex_restores(
        tmp_path: Path) -> None:
    environment = _environment()
    process = subprocess.Popen(
        [sys.executable, "-m", "bench.cli", "run", "drive-check", "--out", str(tmp_path),
         "--dut", "SN-7", *LONG_DRIVE_CHECK], cwd=ROOT, env=environment,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    folder = _wait_for_flushed_rows(tmp_path, 2000, process)
    process.send_signal(signal.SIGKILL)
    process.wait(timeout=30)

    results = json.loads((folder / "results.json").read_text())
    assert results["outcome"] == "RUNNING" and results["metadata"]["dut"] == "SN-7"
    assert results["measurements"]["drives_enabled"]["value"] == 1  # kept as it was taken
    kept = read_signals(folder)  # the stream, up to its last complete batch
    assert len(kept) >= 2000 and kept.column("cycle").to_pylist()[:3] == [1, 2, 3]
    assert (folder / "run.log").stat().st_size > 0
    assert "measurement drives_enabled" in (folder / "run.log").read_text()

    listed = _bench("runs", "--out", str(tmp_path), env=environment)
    line = next(row for row in listed.stdout.splitlines() if folder.name in row)
    assert "INCOMPLETE" in line and str(folder) in line

    (tmp_path / "index.sqlite").unlink()
    reindexed = _bench("reindex", "--out", str(tmp_path), env=environment)
    assert reindexed.returncode == 0, reindexed.stderr
    assert f"recovered {folder.name} as INCOMPLETE" in reindexed.stdout
    listed = _bench("runs", "--out", str(tmp_path), "--outcome", "incomplete",
                    env=environment)
    assert folder.name in listed.stdout and "not in the index" not in listed.stdout
    recovered = json.loads((folder / "results.json").read_text())
    assert recovered["outcome"] == "INCOMPLETE" and "last flush" in recovered["reason"]
    table = pq.read_table(folder / "signals.parquet")
    assert len(table) >= len(kept) and not (folder / "signals.arrows").exists()
    verified = subprocess.run(
        [sys.executable, "-m", "rerun", "rrd", "verify", str(folder / "signals.rrd")],
        capture_output=True, text=True, timeout=120, check=False, env=environment)
    assert verified.returncode == 0, verified.stderr
    assert (folder / "report.html").exists() and (folder / "report.pdf").exists()


def _run(capsys: pytest.CaptureFixture[str], out: Path, *args: str) -> tuple[int, str, Path]:
    code = main(["run", "drive-check", "--out", str(out), *args])
    stdout, stderr = capsys.readouterr()
    return code, stderr, Path(stdout.split()[-1])


@pytest.mark.parametrize("damage", ["corrupt", "folder", "locked"])
def test_an_unusable_index_costs_no_run(capsys: pytest.CaptureFixture[str], tmp_path: Path,
                                        monkeypatch: pytest.MonkeyPatch, damage: str) -> None:
    path = tmp_path / "index.sqlite"
    holder = None
    if damage == "corrupt":
        path.write_bytes(b"this is no database" * 100)
    elif damage == "folder":
        path.mkdir()
    else:
        sqlite3.connect(path).close()
        holder = subprocess.Popen([sys.executable, "-c", (
            "import sqlite3, sys, time\n"
            f"c = sqlite3.connect({str(path)!r}, isolation_level=None)\n"
            "c.execute('BEGIN EXCLUSIVE'); print('locked', flush=True); time.sleep(60)")],
            stdout=subprocess.PIPE, text=True)
        assert holder.stdout is not None and holder.stdout.readline().strip() == "locked"
        monkeypatch.setattr(bench.index, "LOCK_TIMEOUT_S", 0.3)
    try:
        code, stderr, folder = _run(capsys, tmp_path)
    finally:
        if holder is not None:
            holder.kill()
            holder.wait()
    assert code == 0  # the run's outcome, not the index's
    assert json.loads((folder / "results.json").read_text())["outcome"] == "PASS"
    lines = stderr.splitlines()
    assert lines and all("not indexed" in line and "bench reindex" in line for line in lines)
    assert "Traceback" not in stderr
    if damage != "folder":
        assert main(["reindex", "--out", str(tmp_path)]) == 0
        capsys.readouterr()
        assert [r.run_id for r in bench.index.list_runs(tmp_path)] == [folder.name]
    else:
        assert main(["reindex", "--out", str(tmp_path)]) == 2
        assert "is a folder" in capsys.readouterr().err


def test_a_signal_or_failure_while_writing_outputs_loses_neither_results_nor_index(
        capsys: pytest.CaptureFixture[str], tmp_path: Path,
        monkeypatch: pytest.MonkeyPatch) -> None:
    def interrupted_report(*_args: object) -> None:
        os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C while the report is written
        os.kill(os.getpid(), signal.SIGTERM)
        raise RuntimeError("the figures broke")

    monkeypatch.setattr(bench.session, "write_reports", interrupted_report)
    code, stderr, folder = _run(capsys, tmp_path)
    assert code == 0 and "report not written" in stderr and "bench report" in stderr
    assert json.loads((folder / "results.json").read_text())["outcome"] == "PASS"
    assert [(r.run_id, r.outcome) for r in bench.index.list_runs(tmp_path)] == [
        (folder.name, "PASS")]
    assert "while writing the run's outputs" in (folder / "run.log").read_text()


def test_a_signal_while_the_plant_truth_is_taken_keeps_the_record(
        capsys: pytest.CaptureFixture[str], tmp_path: Path,
        monkeypatch: pytest.MonkeyPatch) -> None:
    from sim.plants.free_motor import FreeMotorPlant

    truth = FreeMotorPlant.truth

    def interrupted_truth(self: FreeMotorPlant) -> object:
        os.kill(os.getpid(), signal.SIGTERM)
        return truth(self)

    monkeypatch.setattr(FreeMotorPlant, "truth", interrupted_truth)
    code, _, folder = _run(capsys, tmp_path)
    results = json.loads((folder / "results.json").read_text())
    assert code == 0 and results["outcome"] == "PASS" and results["sim_truth"]
    assert bench.index.list_runs(tmp_path)[0].outcome == "PASS"


def test_disk_full_is_an_aborted_run_naming_the_disk(capsys: pytest.CaptureFixture[str],
                                                     tmp_path: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    flush = SignalRecorder.flush
    calls = []

    def full_disk(self: SignalRecorder) -> None:
        calls.append(1)
        if len(calls) > 2:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        flush(self)

    monkeypatch.setattr(SignalRecorder, "flush", full_disk)
    monkeypatch.setattr(SignalRecorder, "__init__", _small_flushes(SignalRecorder.__init__))
    code, stderr, folder = _run(capsys, tmp_path)
    assert code == 3 and stderr.startswith("bench: aborted: disk full writing ")
    assert str(folder) in stderr and "No space left on device" in stderr
    assert json.loads((folder / "results.json").read_text())["outcome"] == "ABORTED"


def _small_flushes(init):  # type: ignore[no-untyped-def]
    def small(self, *args, **kwargs):  # type: ignore[no-untyped-def]
        init(self, *args, **{**kwargs, "flush_rows": 50})
    return small


def test_disk_full_when_the_record_is_written_is_exit_3(capsys: pytest.CaptureFixture[str],
                                                         tmp_path: Path,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    writes = []
    real = bench.session.write_atomic

    def full_at_the_end(path: Path, text: str) -> None:
        writes.append(path.name)
        if path.name == "results.json" and '"RUNNING"' not in text:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real(path, text)

    monkeypatch.setattr(bench.session, "write_atomic", full_at_the_end)
    code = main(["run", "drive-check", "--out", str(tmp_path)])
    stderr = capsys.readouterr().err
    assert code == 3 and stderr.count("\n") == 1
    assert stderr.startswith("bench: aborted: disk full writing ") and str(tmp_path) in stderr
