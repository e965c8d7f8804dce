"""Sweep throughput on Dask: the same N drive-check points as a plain in-process loop, as a
sweep on a LocalCluster of 1 worker and of 2 workers; the speed-up of 2 workers over 1
and the engine's cost per run over the plain loop.

    PYTHONPATH=. python benchmarks/sweep_throughput.py --points 8

The points are a grid over procedure.csp_move_rad (distinct runs, one seed); every variant
writes its run folders (reports left to `bench report`, as sweeps do by default) to a
folder of its own. The loop runs one warm-up run first (imports), so its figure is the
runs alone; the sweep figures include starting and stopping the cluster, which is what a
user waits for.
"""

from __future__ import annotations

import argparse
import io
import sys
import tempfile
import time
from pathlib import Path

from bench.session import RunRequest, run_procedure
from bench.sweep.command import SweepRequest, run_sweep
from bench.sweep.design import SweepDesign

PROCEDURE = "drive-check"


def design(points: int) -> SweepDesign:
    """N distinct drive-check runs (CSP move of 0.5 .. 1.5 rad)."""
    moves = tuple(round(0.5 + i / max(points - 1, 1), 4) for i in range(points))
    return SweepDesign(PROCEDURE, grid={"procedure.csp_move_rad": moves})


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


def on_cluster(sweep: SweepDesign, out: Path, workers: int) -> float:
    """Wall time (s) of the whole sweep on a LocalCluster of `workers` (start to stop)."""
    started = time.monotonic()
    outcome = run_sweep(SweepRequest(sweep, out_dir=out, workers=workers), io.StringIO())
    elapsed = time.monotonic() - started
    assert outcome.exit_code == 0, [r.reason for r in outcome.rows if r.outcome != "PASS"]
    return elapsed


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--points", type=int, default=8)
    args = parser.parse_args()
    sweep = design(args.points)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        loop_s = plain_loop(sweep, root / "loop")
        one_s = on_cluster(sweep, root / "one", 1)
        two_s = on_cluster(sweep, root / "two", 2)
    n = args.points
    print(f"{n} {PROCEDURE} points\n")
    print("| variant | wall s | s per run | runs per minute |")
    print("| --- | --- | --- | --- |")
    for name, wall_s in (("plain in-process loop", loop_s), ("sweep, 1 worker", one_s),
                         ("sweep, 2 workers", two_s)):
        print(f"| {name} | {wall_s:.1f} | {wall_s / n:.2f} | {60 * n / wall_s:.1f} |")
    print(f"\nspeed-up 2 workers / 1 worker: {one_s / two_s:.2f}x")
    print(f"engine overhead per run (1 worker against the loop, cluster start included): "
          f"{(one_s - loop_s) / n:+.2f} s ({100 * (one_s - loop_s) / loop_s:+.0f} %)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
