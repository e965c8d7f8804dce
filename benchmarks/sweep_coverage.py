"""Coverage of the 95 % intervals over seeds: spring-calibration and vsa-datasheet.

    PYTHONPATH=. python benchmarks/sweep_coverage.py --seeds 40 --out /tmp/coverage

Each procedure runs as a `bench sweep` of N seeds (sim.seed 0 .. N-1) at a short schedule
(the one below, printed with the figures) on a LocalCluster of `--workers` processes; the
sweep report and sweep.parquet land in OUT/sweeps/ID/. Prints, per fitted figure, how often
its 95 % interval held the plant's truth, the Clopper-Pearson interval of that rate and the
verdict, as a Markdown table. A run that aborted (e.g. the lock-step clock's 1 s wall-time
wait for TPDOs ran out on a loaded machine) gives no answer, so seeds are added until N
runs finished. A rerun with the same --out reuses the finished points.
"""

from __future__ import annotations

import argparse
import io
import sys
import time
from pathlib import Path

from bench.sweep.command import SweepRequest, default_sweep_id, run_sweep
from bench.sweep.coverage import FINISHED, coverage
from bench.sweep.design import SweepDesign

SCHEDULES: dict[str, tuple[str, ...]] = {
    "spring-calibration": ("procedure.steps=3", "procedure.move_speed_mm_s=40.0",
                           "procedure.settle_s=0.2", "procedure.average_s=0.2",
                           "procedure.tare_s=0.2", "procedure.pose_average_s=0.2"),
    "vsa-datasheet": ("procedure.torque_deformation.preset_fractions=[0.0, 1.0]",
                      "procedure.torque_deformation.approaches=1",
                      "procedure.settling.hold_s=0.1", "procedure.limits.hold_s=0.15",
                      "procedure.limits.ramp_s=1.0"),
}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=40, help="finished runs wanted")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("/tmp/stiffbench-coverage"))
    parser.add_argument("--procedure", action="append", choices=sorted(SCHEDULES))
    args = parser.parse_args()
    for procedure in args.procedure or list(SCHEDULES):
        sets = SCHEDULES[procedure]
        started = time.monotonic()
        seeds = args.seeds
        sweep_id = default_sweep_id(SweepDesign(procedure, sets, seeds=seeds), "")
        while True:  # more seeds until `--seeds` runs finished (an aborted run has no answer)
            outcome = run_sweep(SweepRequest(SweepDesign(procedure, sets, seeds=seeds),
                                             out_dir=args.out, workers=args.workers,
                                             sweep_id=sweep_id), io.StringIO())
            finished = sum(r.outcome in FINISHED for r in outcome.rows)
            if finished >= args.seeds or outcome.interrupted:
                break
            seeds += args.seeds - finished
        wall_s = time.monotonic() - started
        outcomes = {o: sum(r.outcome == o for r in outcome.rows)
                    for o in sorted({r.outcome for r in outcome.rows})}
        print(f"\n{procedure}: {len(outcome.rows)} seeds ({outcomes}) in {wall_s:.0f} s, "
              f"sweep {outcome.sweep_id}\n  --set " + " --set ".join(sets))
        print("\n| measurement | seeds | covered | coverage | binomial 95 % | verdict |")
        print("| --- | --- | --- | --- | --- | --- |")
        for c in coverage(outcome.rows):
            print(f"| {c.name} | {c.seeds} | {c.covered} | {100 * c.rate:.1f} % | "
                  f"{100 * c.low:.1f} .. {100 * c.high:.1f} % | {c.verdict} |")
        sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
