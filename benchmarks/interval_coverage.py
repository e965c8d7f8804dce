"""Coverage of the reported 95 % intervals over seeds: how often each holds the plant's truth.

    PYTHONPATH=. python benchmarks/interval_coverage.py [--seeds 40] [--procedure NAME]

Runs vsa-datasheet and spring-calibration in-process, each at the shortest schedule that still
measures every figure (SCHEDULES), once per seed 0 .. seeds-1, and for every 95 % interval a
run reports (`intervals`: the fits' `..._ci95...` beside the value) counts the seeds whose
interval holds the simulated plant's truth. An honest interval holds it in about 95 % of the
seeds (issue 11 asks for >= 90 % over >= 30 seeds). Unlike benchmarks/sweep_coverage.py, which
counts the measurements' intervals, this counts every interval the fits report (spring-model
parameters, gravity moment, gear ratio, each cable's rate and rest length).
"""

from __future__ import annotations

import argparse
import io
import json
import math
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

from bench.session import RunRequest, run_procedure

SCHEDULES: dict[str, tuple[str, ...]] = {
    "vsa-datasheet": ("procedure.torque_deformation.preset_fractions=[0.0, 1.0]",
                      "procedure.torque_deformation.approaches=1",
                      "procedure.settling.hold_s=0.1", "procedure.limits.hold_s=0.15",
                      "procedure.limits.ramp_s=1.0"),
    "spring-calibration": ("procedure.steps=5", "procedure.move_speed_mm_s=40.0",
                           "procedure.settle_s=0.3", "procedure.average_s=0.3",
                           "procedure.tare_s=0.2", "procedure.pose_average_s=0.3"),
}
"""The shortest schedule of each procedure that still measures every interval it reports."""

Interval = tuple[float, float, float]
"""(low, high, truth) of one reported interval."""


def _fit_parameters(fit: dict, truth: dict, prefix: str) -> Iterator[tuple[str, Interval]]:
    """The fitted spring parameters that the truth has, with their intervals."""
    for name, low, high in zip(fit["names"], fit["ci95_low"], fit["ci95_high"], strict=True):
        if name in truth["spring"] and high > low:
            yield f"{prefix}.{name}", (low, high, truth["spring"][name])


def vsa_intervals(results: dict) -> dict[str, Interval]:
    """Every 95 % interval of a vsa-datasheet run with the plant's truth beside it."""
    fits, truth = results["fits"], results["sim_truth"]
    found: dict[str, Interval] = {}
    unloaded = fits["unloaded_stiffness"]
    rated = max(unloaded, key=float)
    for name, preset in (("sigma_min_unloaded", "0"), ("sigma_max_unloaded", rated)):
        low, high = unloaded[preset]["fitted_ci95_nm_per_rad"]
        found[name] = (low, high, truth[name])
    if "sigma_max" in results["measurements"]:
        low, high = fits["sigma_max"]["ci95_nm_per_rad"]
        found["sigma_max"] = (low, high, truth["sigma_max"])
    low, high = fits["omega"]["ci95_rad_s"]
    found["omega_max"] = (low, high, truth["omega_max"])
    found.update(_fit_parameters(fits["spring_model"], truth, "spring_model"))
    found.update(_fit_parameters(fits["clamp_spring_model"], truth, "clamp_spring_model"))
    low, high = fits["gravity_moment"]["ci95_nm"]
    found["gravity_moment"] = (low, high, truth["gravity_moment_nm"])
    low, high = fits["motor_to_link_ratio"]["ci95"]
    found["motor_to_link_ratio"] = (low, high,
                                    truth["stage_ratio"] * (truth["harmonic_ratio"] + 1.0))
    return found


def spring_intervals(results: dict) -> dict[str, Interval]:
    """Every 95 % interval of a spring-calibration run with the plant's truth beside it."""
    fits, truth = results["fits"], results["sim_truth"]
    found: dict[str, Interval] = {}
    for cable in (1, 2, 3):
        fit = fits[f"spring_{cable}"]
        low, high = fit["spring_rate_ci95_n_per_mm"]
        found[f"spring_rate_{cable}"] = (low, high, truth[f"spring_rate_{cable}"])
        low, high = fit["rest_length_ci95_mm"]
        found[f"rest_length_{cable}"] = (low, high, truth[f"rest_length_{cable}"])
    return found


INTERVALS = {"vsa-datasheet": vsa_intervals, "spring-calibration": spring_intervals}


def run_seed(procedure: str, seed: int, out: Path, extra: tuple[str, ...] = ()) -> dict:
    """results.json of one in-process run of `procedure` at its SCHEDULES entry and `seed`."""
    _, folder = run_procedure(RunRequest(procedure=procedure, sets=(*SCHEDULES[procedure],
                                                                     *extra),
                                         out_dir=out, seed=seed),
                              stdin=io.StringIO(), stderr=io.StringIO())
    results: dict = json.loads((folder.path / "results.json").read_text())
    return results


def coverage(procedure: str, seeds: range, out: Path, extra: tuple[str, ...] = ()
             ) -> tuple[dict[str, float], dict[str, float], list[str]]:
    """Per interval, the fraction of seeds whose interval holds the truth and the median
    half width relative to the truth; and the outcome of each seed's run."""
    held: dict[str, list[bool]] = {}
    widths: dict[str, list[float]] = {}
    outcomes = []
    for seed in seeds:
        results = run_seed(procedure, seed, out, extra)
        outcomes.append(results["outcome"])
        for name, (low, high, truth) in INTERVALS[procedure](results).items():
            held.setdefault(name, []).append(low <= truth <= high)
            widths.setdefault(name, []).append(0.5 * (high - low) / abs(truth)
                                               if truth else math.nan)
    fractions = {name: sum(values) / len(values) for name, values in held.items()}
    median = {name: sorted(values)[len(values) // 2] for name, values in widths.items()}
    return fractions, median, outcomes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=40)
    parser.add_argument("--procedure", choices=tuple(SCHEDULES), action="append")
    args = parser.parse_args()
    for procedure in args.procedure or tuple(SCHEDULES):
        start = time.perf_counter()
        with tempfile.TemporaryDirectory() as tmp:
            fractions, widths, outcomes = coverage(procedure, range(args.seeds), Path(tmp))
        elapsed = time.perf_counter() - start
        passed = outcomes.count("PASS")
        print(f"\n{procedure}: {args.seeds} seeds, {passed} PASS, {elapsed:.0f} s wall")
        print(f"{'interval':40s} {'coverage':>9s} {'half width':>11s}")
        for name, fraction in fractions.items():
            print(f"{name:40s} {100 * fraction:8.0f} % {100 * widths[name]:10.3g} %")


if __name__ == "__main__":
    main()
