"""Sweep throughput on Dask: the same N drive-check points as a plain in-process loop and as
a sweep on a LocalCluster of 1 and of 2 workers; the speed-up of 2 workers over 1 and the
engine's cost per run over the plain loop.

    PYTHONPATH=. python benchmarks/sweep_throughput.py --points 16

The points are a grid over procedure.csp_move_rad (distinct runs, one seed), each writing
its run folder (reports left to `bench report`, as sweeps do by default). Start-up is
measured apart from throughput: the loop runs one warm-up run first (imports); each
cluster is started, every worker runs one warm-up point, then the N points go through the
engine (`run_points`: tasks, results back, points.jsonl) on the warm cluster. The start-up
figure is starting the cluster and warming its workers, what a user waits for once per
sweep.
"""

from __future__ import annotations

import argparse
import io
import os
import sys
import tempfile
import time
from pathlib import Path

from bench.session import RunRequest, run_procedure
from bench.sweep.design import SweepDesign
from bench.sweep.engine import dask_client, run_points

PROCEDURE = "drive-check"


def design(points: int, first_rad: float = 0.5) -> SweepDesign:
    """N distinct drive-check runs (CSP moves from `first_rad`, 1 mrad apart)."""
    return SweepDesign(PROCEDURE, grid={"procedure.csp_move_rad": tuple(
        round(first_rad + 0.001 * i, 4) for i in range(points))})


def plain_loop(sweep: SweepDesign, out: Path) -> float:
    """Wall time (s) of every point as a plain run_procedure, one after the other."""
    run_procedure(RunRequest(PROCEDURE, out_dir=out / "warm-up", render_reports=False),
                  stdin=io.StringIO(), stderr=io.StringIO())
    started = time.monotonic()
    for point in sweep.points():
        run_procedure(RunRequest(PROCEDURE, sets=point.sets, seed=point.seed, out_dir=out,
                                 render_reports=False),
                      stdin=io.StringIO(), stderr=io.StringIO())
    return time.monotonic() - started


def on_cluster(sweep: SweepDesign, out: Path, workers: int) -> tuple[float, float]:
    """(start-up s, wall s of the N points) on a warm LocalCluster of `workers`."""
    started = time.monotonic()
    with dask_client(workers, None) as client:
        warm_up = design(workers, first_rad=2.0)
        run_points(warm_up, out / "warm-up", out_dir=out, sweep_id="warm-up",
                   config_file=None, workers=None, scheduler=None,
                   progress=lambda *_: None, client=client)
        assert len(client.scheduler_info()["workers"]) == workers
        ready = time.monotonic()
        results = run_points(sweep, out / "sweep", out_dir=out, sweep_id="sweep",
                             config_file=None, workers=None, scheduler=None,
                             progress=lambda *_: None, client=client)
        finished = time.monotonic()
    assert all(r.exit_code == 0 for r in results.values()), [
        r.error for r in results.values() if r.exit_code]
    assert len(results) == len(sweep.points())
    return ready - started, finished - ready


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--points", type=int, default=16)
    args = parser.parse_args()
    sweep = design(args.points)
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        loop_s = plain_loop(sweep, root / "loop")
        start_one_s, one_s = on_cluster(sweep, root / "one", 1)
        start_two_s, two_s = on_cluster(sweep, root / "two", 2)
    n = args.points
    print(f"{n} {PROCEDURE} points on {os.cpu_count()} cores; load average (1 min) "
          f"{load_before:.1f} before, {os.getloadavg()[0]:.1f} after\n")
    print("| variant | start-up s | wall s (N points) | s per run | runs per minute |")
    print("| --- | --- | --- | --- | --- |")
    for name, start_s, wall_s in (("plain in-process loop", 0.0, loop_s),
                                  ("sweep, 1 worker", start_one_s, one_s),
                                  ("sweep, 2 workers", start_two_s, two_s)):
        print(f"| {name} | {start_s:.1f} | {wall_s:.1f} | {wall_s / n:.2f} | "
              f"{60 * n / wall_s:.1f} |")
    print(f"\nspeed-up 2 workers / 1 worker: {one_s / two_s:.2f}x "
          f"(start-up included: {(start_one_s + one_s) / (start_two_s + two_s):.2f}x)")
    print(f"engine overhead per run (1 warm worker against the loop): "
          f"{(one_s - loop_s) / n:+.3f} s ({100 * (one_s - loop_s) / loop_s:+.1f} %)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
