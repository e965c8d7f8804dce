"""`bench sweep` on a real Dask LocalCluster: every point measures bit for bit what a plain
run of its config and seed does, a failed point is kept with its reason, the sweep's runs
are in the index under its id, a rerun runs nothing again, and Ctrl-C keeps what finished
and shuts the cluster down."""

from __future__ import annotations

import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from bench.cli import main
from bench.session import RunRequest, run_procedure
from bench.sweep.command import SweepRequest, run_sweep
from bench.sweep.design import design_from_options

ROOT = Path(__file__).resolve().parents[3]


def _design(grid: str, seeds: int) -> object:
    return design_from_options("drive-check", sets=["procedure.settle_s=0.02"], grid=[grid],
                               sample=[], samples=1, seeds=seeds, design_seed=0)


def test_every_point_measures_what_a_plain_run_of_its_config_and_seed_does(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    design = _design("plant.inertia_kg_m2=1e-5,2e-5,-1.0", seeds=2)
    out = tmp_path / "sweep"
    outcome = run_sweep(SweepRequest(design, out_dir=out, workers=2),  # type: ignore[arg-type]
                        io.StringIO())
    assert len(outcome.rows) == 6
    failed = [r for r in outcome.rows if r.outcome == "ERROR"]
    assert len(failed) == 2 and all("plant.inertia_kg_m2" in r.reason for r in failed)
    assert outcome.exit_code == 3  # a point left no run; the others still ran
    for row in (r for r in outcome.rows if r.outcome != "ERROR"):
        record, folder = run_procedure(
            RunRequest("drive-check", sets=row.point.sets, seed=row.point.seed,
                       out_dir=tmp_path / "plain", render_reports=False),
            stdin=io.StringIO(), stderr=io.StringIO())
        plain = json.loads((folder.path / "results.json").read_text())
        assert row.outcome == plain["outcome"] == "PASS"
        assert row.measurements() == plain["measurements"]  # bit for bit, intervals too
        assert row.truth() == plain["sim_truth"]
        assert record.seed == row.point.seed

    table = pq.read_table(outcome.folder / "sweep.parquet")
    assert table.num_rows == 6
    assert sorted(set(table.column("plant.inertia_kg_m2").to_pylist())) == [-1.0, 1e-5, 2e-5]
    assert "max_following_error_rad_high95" in table.column_names
    assert (outcome.folder / "report.html").is_file()

    assert main(["runs", "--out", str(out), "--sweep", outcome.sweep_id]) == 0
    listed = capsys.readouterr().out
    assert all(r.run_id in listed for r in outcome.rows if r.run_id)
    assert sum(outcome.sweep_id in (folder / "config.toml").read_text()
               for folder in out.iterdir() if (folder / "config.toml").is_file()) == 4

    folders = sorted(out.iterdir())
    again = io.StringIO()
    rerun = run_sweep(SweepRequest(design, out_dir=out, workers=2),  # type: ignore[arg-type]
                      again)
    assert "6 done already" in again.getvalue() and "[" not in again.getvalue()
    assert sorted(out.iterdir()) == folders and len(rerun.rows) == 6


def _bench(*args: str, **options: object) -> subprocess.Popen[str]:
    environment = {**os.environ, "PYTHONPATH": f"{ROOT}{os.pathsep}"
                   + os.environ.get("PYTHONPATH", "")}
    return subprocess.Popen([sys.executable, "-m", "bench.cli", *args], env=environment,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            **options)  # type: ignore[call-overload]


def test_ctrl_c_keeps_the_finished_points_shuts_the_cluster_down_and_a_rerun_finishes(
        tmp_path: Path) -> None:
    arguments = ("sweep", "drive-check", "--seeds", "2", "--set", "procedure.settle_s=0.02",
                 "--workers", "1", "--id", "interrupted", "--out", str(tmp_path))
    sweep = _bench(*arguments, start_new_session=True)
    points = tmp_path / "sweeps" / "interrupted" / "points.jsonl"
    deadline = time.monotonic() + 300
    while not (points.exists() and points.read_text().count("\n") >= 1):
        assert sweep.poll() is None, sweep.communicate()
        assert time.monotonic() < deadline, "no point finished in 300 s"
        time.sleep(0.2)
    os.killpg(sweep.pid, signal.SIGINT)  # Ctrl-C: the terminal signals the whole group
    stdout, stderr = sweep.communicate(timeout=120)
    assert sweep.returncode == 3, stderr
    assert "interrupted: 1 of 2 points done" in stdout and "Traceback" not in stderr
    deadline = time.monotonic() + 30
    while True:  # every worker process of the cluster is gone
        try:
            os.killpg(sweep.pid, 0)
        except ProcessLookupError:
            break
        assert time.monotonic() < deadline, "cluster processes left behind"
        time.sleep(0.2)
    assert points.read_text().count("\n") == 1

    rerun = _bench(*arguments)
    stdout, stderr = rerun.communicate(timeout=300)
    assert rerun.returncode == 0, stderr
    assert "1 done already" in stdout
    assert [line[:5] for line in stdout.splitlines() if line.startswith("[")] == ["[2/2]"]
    assert points.read_text().count("\n") == 2
