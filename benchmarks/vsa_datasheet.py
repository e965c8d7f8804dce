"""Speed of the default `bench run vsa-datasheet`: wall time and simulated s per wall s.

    python benchmarks/vsa_datasheet.py [--repeats 1] [--out DIR]

Runs the default vsa-datasheet in-process, lock-step, exactly as `bench run vsa-datasheet`
does (bench.session.run_procedure: config, bus, simulated bench, drivers, procedure, run
folder, report), and prints per run the wall time of the whole run, the cycle clock's wall
time and its simulated seconds per wall second, against the 120 s limit and 30 s goal.
Figures are medians over the repeats, since the machine may be shared.
"""

from __future__ import annotations

import argparse
import io
import statistics
import tempfile
import time
from pathlib import Path

from bench.session import RunRequest, run_procedure

LIMIT_S = 120.0
GOAL_S = 30.0


def run_once(out: Path) -> tuple[float, float, float, float, str]:
    """One default run: (total wall s, clock wall s, simulated s per wall s, simulated s,
    outcome)."""
    start = time.perf_counter()
    record, _ = run_procedure(RunRequest(procedure="vsa-datasheet", out_dir=out),
                              stdin=io.StringIO(), stderr=io.StringIO())
    total = time.perf_counter() - start
    stats = record.cycle_stats
    return (total, stats.wall_s, stats.sim_s_per_wall_s, stats.count * stats.period_s,
            record.outcome.value)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--out", type=Path, default=None,
                        help="run folders go here (default: a temporary directory)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as scratch:
        out = args.out or Path(scratch)
        runs = [run_once(out) for _ in range(args.repeats)]
    for total, clock, rate, simulated, outcome in runs:
        print(f"vsa-datasheet {outcome}: {total:.1f} s wall ({clock:.1f} s in the cycle "
              f"clock), {simulated:.1f} simulated s, {rate:.2f} simulated s per wall s")
    total = statistics.median(r[0] for r in runs)
    rate = statistics.median(r[2] for r in runs)
    verdict = "within the goal" if total <= GOAL_S else (
        "within the limit" if total <= LIMIT_S else "OVER THE LIMIT")
    print(f"median: {total:.1f} s wall, {rate:.2f} simulated s per wall s; {verdict} "
          f"(goal {GOAL_S:g} s, limit {LIMIT_S:g} s)")


if __name__ == "__main__":
    main()
