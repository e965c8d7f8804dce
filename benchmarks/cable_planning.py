"""Cable robot model and planner speed: kinetostatics throughput and the circle plan.

    python benchmarks/cable_planning.py [--repeats 5]

Prints forward kinetostatics solves per second (one vectorised call for 10,000 poses), the
optimisation time per trajectory point (warm-started, velocity-limited; and cold, per point),
and the time of the whole 360-point velocity-limited circle plan against its 0.5 s goal (issue 12).
Figures are medians over the repeats, since the machine may be shared.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import numpy as np

from models.cable_robot import CableRobotParams, equilibrium, l1_for_extensions
from models.planning.objectives import MaxStiffness
from models.planning.paths import circle_path
from models.planning.trajectory import plan_raw, plan_soft, plan_velocity_limited

PARAMS = CableRobotParams()
N_POSES = 10_000
DT_S = 0.1
MAX_SPEED_M_S = 0.02
CIRCLE_GOAL_S = 0.5


def timed(run: Callable[[], object], repeats: int) -> tuple[float, object]:
    """Median wall time (s) of repeats calls and the last call's result."""
    times, result = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        result = run()
        times.append(time.perf_counter() - start)
    return statistics.median(times), result


def random_taut_configurations(n: int) -> tuple[np.ndarray, np.ndarray]:
    """n slider settings (l1, l2) whose cables are all taut near the centre."""
    rng = np.random.default_rng(0)
    l2 = rng.uniform(*PARAMS.slider_travel_m, size=(n, 3))
    x = rng.uniform(-0.08, 0.08, size=(n, 2))
    return l1_for_extensions(PARAMS, l2, x, rng.uniform(0.005, 0.09, size=(n, 3))), l2


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    repeats = parser.parse_args().repeats

    l1, l2 = random_taut_configurations(N_POSES)
    seconds, eq = timed(lambda: equilibrium(PARAMS, l1, l2, (0.0, 0.0)), repeats)
    print(f"forward kinetostatics: {N_POSES / seconds:,.0f} solves/s "
          f"({N_POSES} poses in {seconds * 1e3:.1f} ms; Newton iterations median "
          f"{np.median(eq.iterations):.0f}, max {eq.iterations.max()}; "
          f"converged {eq.converged.mean():.2%}, worst residual {eq.residual_n.max():.1e} N)")

    path = circle_path()
    objective = MaxStiffness()
    seconds, plan = timed(lambda: plan_velocity_limited(
        PARAMS, path, objective, dt_s=DT_S, max_speed_m_s=MAX_SPEED_M_S), repeats)
    verdict = "PASS" if seconds <= CIRCLE_GOAL_S else "FAIL"
    print(f"velocity-limited circle plan ({len(path)} points, {MAX_SPEED_M_S * 1e3:.0f} mm/s, "
          f"dt {DT_S} s): {seconds:.3f} s, goal <= {CIRCLE_GOAL_S} s: {verdict}")
    print(f"  per point {seconds / len(path) * 1e3:.2f} ms (SQP iterations mean "
          f"{plan.iterations.mean():.1f}; all feasible: {bool(plan.feasible.all())}; "
          f"peak speed {plan.peak_speed_m_s() * 1e3:.2f} mm/s)")
    seconds, _ = timed(lambda: plan_raw(PARAMS, path, objective, dt_s=DT_S), 1)
    print(f"raw per-point plan (cold single start): {seconds:.3f} s, "
          f"{seconds / len(path) * 1e3:.2f} ms per point")
    seconds, _ = timed(lambda: plan_soft(PARAMS, path, objective, dt_s=DT_S), repeats)
    print(f"soft plan (closed form): {seconds * 1e3:.2f} ms")


if __name__ == "__main__":
    main()
