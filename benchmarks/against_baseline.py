"""Performance against an older checkout of StiffBench, measured in the same run.

    PYTHONPATH=. python benchmarks/against_baseline.py --baseline /path/to/old/checkout
    git worktree add /tmp/baseline 732abec   # e.g. the tree issue 12 calls "today"

Every figure is taken on both trees in the same session, alternating (baseline, this tree,
baseline, ...) so that a change in the machine's load hits both alike, and printed as the
ratio this tree / baseline, with the machine's load average beside it:

- lock-step 3-drive bench: the peer script (`../shared/benchmarks/peer_canopen_lockstep.py`,
  the `canopen` lock-step bench and the one-thread python-can floor of the same frames) with
  each tree's `benchmarks/lockstep_bench.py` as its extra bench: cycles/s, the ratio to the
  peer and to the floor of the same run, simulated s per wall s (1 kHz cycles);
- `bench run PROCEDURE` wall time of the default schedules (vsa-datasheet, circle-tracking,
  stiffness-modulation), in-process, lock-step, each in a fresh folder;
- the 360-point velocity-limited circle plan (each tree's `benchmarks/cable_planning.py`);
- `bench list` wall time.

Medians over `--repeats`. Each command runs in a subprocess with its tree first on
PYTHONPATH, so each tree runs its own code with the same installed libraries.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import TypeVar

HERE = Path(__file__).resolve().parents[1]
PEER = HERE.parent / "shared" / "benchmarks" / "peer_canopen_lockstep.py"
PROCEDURES = ("vsa-datasheet", "circle-tracking", "stiffness-modulation")
CYCLE_RATE_HZ = 1000.0
"""The lock-step bench's cycle rate: cycles/s over it is simulated s per wall s."""
T = TypeVar("T")
CIRCLE_PLAN = re.compile(r"velocity-limited circle plan .*?: ([0-9.]+) s")


def _python(tree: Path, argv: list[str], cwd: Path, timeout_s: float = 1800.0
            ) -> tuple[float, subprocess.CompletedProcess[str]]:
    """Wall time (s) and outcome of `python ARGV` with `tree` first on PYTHONPATH."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    started = time.perf_counter()
    done = subprocess.run([sys.executable, *argv], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=timeout_s, check=False)
    return time.perf_counter() - started, done


def bench_list_s(tree: Path) -> float:
    """Wall time (s) of `bench list`."""
    seconds, done = _python(tree, ["-m", "bench.cli", "list"], tree)
    done.check_returncode()
    return seconds


def procedure_s(tree: Path, procedure: str) -> tuple[float, str]:
    """Wall time (s) of the default `bench run PROCEDURE` and its outcome line."""
    with tempfile.TemporaryDirectory() as out:
        seconds, done = _python(tree, ["-m", "bench.cli", "run", procedure, "--out", out], tree)
    last = (done.stdout.strip().splitlines() or ["(no output)"])[-1]
    return seconds, last.split()[0] if done.returncode in (0, 1) else f"exit {done.returncode}"


def circle_plan_s(tree: Path) -> float:
    """The velocity-limited 360-point circle plan's time (s) as the tree's benchmark prints."""
    _, done = _python(tree, ["benchmarks/cable_planning.py", "--repeats", "3"], tree)
    match = CIRCLE_PLAN.search(done.stdout)
    if match is None:
        raise RuntimeError(f"{tree}: cable_planning printed no circle plan: {done.stderr}")
    return float(match.group(1))


def lockstep(tree: Path, seconds: float) -> dict[str, float]:
    """Mean cycle time (us) of the tree's lock-step bench, the peer and the floor, one run."""
    with tempfile.TemporaryDirectory() as folder:
        report = Path(folder) / "peer.json"
        _, done = _python(tree, [str(PEER), "--repeats", "1", "--seconds", str(seconds),
                                 "--no-probe", "--json", str(report), "--extra",
                                 "benchmarks.lockstep_bench:make_bench"], tree)
        if not report.exists():
            raise RuntimeError(f"{tree}: the peer script wrote no figures: {done.stderr}")
        summary = json.loads(report.read_text())["summary"]
    return {name: summary[name]["mean_us"]["median"]
            for name in ("stiffbench", "peer", "floor-1t")}


def alternate(repeats: int, measure: Callable[[Path], T], baseline: Path,
              tree: Path) -> tuple[list[T], list[T]]:
    """`measure` on the baseline and on this tree, alternating, `repeats` times each."""
    old: list[T] = []
    new: list[T] = []
    for _ in range(repeats):
        old.append(measure(baseline))
        new.append(measure(tree))
    return old, new


def _load() -> str:
    return "load average " + " ".join(f"{x:.1f}" for x in os.getloadavg())


def report_lockstep(baseline: Path, tree: Path, repeats: int, seconds: float) -> None:
    """Cycles/s against the baseline, the peer and the floor."""
    old, new = alternate(repeats, lambda t: lockstep(t, seconds), baseline, tree)
    ours = statistics.median(r["stiffbench"] for r in new)
    before = statistics.median(r["stiffbench"] for r in old)
    peer = statistics.median(r["peer"] for r in new)
    floor = statistics.median(r["floor-1t"] for r in new)
    print(f"lock-step 3 drives: {1e6 / ours:,.0f} cycles/s ({1e6 / ours / CYCLE_RATE_HZ:.1f} "
          f"simulated s per wall s), baseline {1e6 / before:,.0f}: {before / ours:.2f}x the "
          f"baseline's cycles/s; {peer / ours:.2f}x the peer's ({1e6 / peer:,.0f}); cost "
          f"{ours / floor:.2f}x the one-thread floor (which reaches "
          f"{1e6 / floor / CYCLE_RATE_HZ:.1f} simulated s per wall s)  [{_load()}]")


def report_runs(baseline: Path, tree: Path, repeats: int) -> None:
    """Wall time of each default procedure run against the baseline's."""
    for procedure in PROCEDURES:
        old, new = alternate(repeats, partial(procedure_s, procedure=procedure), baseline,
                             tree)
        before = statistics.median(s for s, _ in old)
        after = statistics.median(s for s, _ in new)
        outcomes = ", ".join(o for _, o in new)
        baseline_outcomes = ", ".join(o for _, o in old)
        print(f"bench run {procedure}: {after:.1f} s wall ({outcomes}), baseline "
              f"{before:.1f} s ({baseline_outcomes}): {after / before:.2f}x  [{_load()}]")


def report_seconds(label: str, measure: Callable[[Path], float], baseline: Path, tree: Path,
                   repeats: int) -> None:
    """One wall-time figure (s) against the baseline's."""
    old, new = alternate(repeats, measure, baseline, tree)
    before, after = statistics.median(old), statistics.median(new)
    print(f"{label}: {after:.3f} s, baseline {before:.3f} s: {after / before:.2f}x  "
          f"[{_load()}]")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", type=Path, required=True,
                        help="an older checkout of the project (a git worktree)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--lockstep-s", type=float, default=5.0,
                        help="timed seconds of each lock-step measurement")
    parser.add_argument("--skip", default="", help="comma-separated: lockstep,runs,plan,list")
    args = parser.parse_args()
    skip = set(filter(None, args.skip.split(",")))
    baseline, tree = args.baseline.resolve(), HERE
    print(f"baseline {baseline}, this tree {tree}, {args.repeats} repeats, {_load()}")
    if "lockstep" not in skip:
        report_lockstep(baseline, tree, args.repeats, args.lockstep_s)
    if "runs" not in skip:
        report_runs(baseline, tree, args.repeats)
    if "plan" not in skip:
        report_seconds("360-point circle plan", circle_plan_s, baseline, tree, args.repeats)
    if "list" not in skip:
        report_seconds("bench list", bench_list_s, baseline, tree, max(args.repeats, 5))


if __name__ == "__main__":
    main()
