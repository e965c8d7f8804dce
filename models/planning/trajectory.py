"""Slider trajectories along an end-effector path (paper Sec. IV, Figs. 7-10).

Three plans, all sampled at the path points, one every dt_s:
- velocity-limited: the configuration optimisation point by point, each warm-started from the
  previous configurations (extrapolated), inside the box |l(k+1) - l(k)| <= v_max dt (eq. 11)
  and, optionally, |l(k+1) - 2 l(k) + l(k-1)| <= a_max dt^2. Limits are constraints of the
  optimisation, not a filter on its output, as the paper asks. The first point is optimised
  without the box (the robot moves there before the path starts).
- raw: every point optimised on its own from the same cold starts, with no velocity limit:
  the jerky per-point optimum of Fig. 7.
- soft: the baseline without stiffness optimisation, the "soft" run of Fig. 10: the base held at
  base_l2_m and the l1 sliders set, in closed form, to the least tension that keeps every spring
  extended by at least soft_extension_m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from models.arrays import Array, BoolArray, IntArray
from models.cable_robot import CableRobotParams, stiffness_matrix
from models.planning import tension_point
from models.planning.config_optimiser import (
    NOMINAL_BASE_L2_M,
    ConfigurationResult,
    PlanningMode,
    optimise_configuration,
    optimise_from,
)
from models.planning.limits import (
    DEFAULT_LIMITS,
    ConstraintMargins,
    PlanningLimits,
    constraint_margins,
)
from models.planning.objectives import Objective
from models.planning.tension_line import tension_line

DEFAULT_SOFT_EXTENSION_M = 0.020


class InfeasiblePlanError(RuntimeError):
    """A velocity-limited plan reached a point that no configuration inside its box can hold."""

    def __init__(self, index: int, pose_m: Array, reason: str) -> None:
        self.index = index
        super().__init__(f"point {index} at ({pose_m[0]:.4f}, {pose_m[1]:.4f}) m cannot be "
                         f"held inside the limits: {reason}")


@dataclass(frozen=True)
class SliderTrajectory:
    """Slider positions along a path with the stiffness they give and the inputs echoed."""

    kind: str                    # "velocity-limited", "raw" or "soft"
    times_s: Array               # (n,)
    poses_m: Array               # (n, 2) the path
    l1_m: Array                  # (n, 3)
    l2_m: Array                  # (n, 3)
    stiffness_n_per_m: Array     # (n, 2, 2)
    eigenvalues_n_per_m: Array   # (n, 2) ascending
    objective_values: Array      # (n,) objective.value of K
    converged: BoolArray         # (n,) the optimiser reported success
    iterations: IntArray           # (n,) optimiser iterations (0 for the closed-form soft plan)
    margins: ConstraintMargins   # each (n,)
    objective: Objective
    mode: PlanningMode
    dt_s: float
    max_speed_m_s: float | None
    max_accel_m_s2: float | None
    params: CableRobotParams
    limits: PlanningLimits

    @property
    def sliders_m(self) -> Array:
        """All six slider positions (n, 6) in m: l1 then l2."""
        return np.hstack([self.l1_m, self.l2_m])

    @property
    def feasible(self) -> BoolArray:
        """(n,) bool: travel, extension and equilibrium met at each point."""
        return self.margins.satisfied(self.limits.equilibrium_tol_n)

    def peak_speed_m_s(self) -> float:
        """Largest slider speed between consecutive points (m/s)."""
        return float(np.abs(np.diff(self.sliders_m, axis=0)).max() / self.dt_s)

    def peak_accel_m_s2(self) -> float:
        """Largest slider acceleration over consecutive point triples (m/s^2)."""
        return float(np.abs(np.diff(self.sliders_m, n=2, axis=0)).max() / self.dt_s**2)


def _trajectory(kind: str, p: CableRobotParams, path: Array, sliders: Array,
                converged: ArrayLike, iterations: ArrayLike, objective: Objective,
                mode: PlanningMode, dt_s: float, w: Array, limits: PlanningLimits,
                max_speed_m_s: float | None = None,
                max_accel_m_s2: float | None = None) -> SliderTrajectory:
    l1, l2 = sliders[:, :3], sliders[:, 3:]
    k = stiffness_matrix(p, l1, l2, path)
    return SliderTrajectory(
        kind=kind, times_s=dt_s * np.arange(len(path), dtype=np.float64), poses_m=path,
        l1_m=l1, l2_m=l2, stiffness_n_per_m=k,
        eigenvalues_n_per_m=np.linalg.eigvalsh(k).astype(np.float64, copy=False),
        objective_values=objective.value(k), converged=np.asarray(converged, dtype=bool),
        iterations=np.asarray(iterations, dtype=int),
        margins=constraint_margins(p, l1, l2, path, w), objective=objective, mode=mode,
        dt_s=dt_s, max_speed_m_s=max_speed_m_s, max_accel_m_s2=max_accel_m_s2, params=p,
        limits=limits)


def _step_box(p: CableRobotParams, history: list[Array], step_m: float,
              accel_step_m: float | None) -> tuple[Array, Array]:
    """Slider box for the next point after history (last one or two points, (6,) in m).

    Travel and velocity always; acceleration where it overlaps them.
    """
    prev = history[-1]
    lo = np.maximum(p.slider_travel_m[0], prev - step_m)
    hi = np.minimum(p.slider_travel_m[1], prev + step_m)
    if accel_step_m is not None and len(history) > 1:
        coast = 2.0 * prev - history[-2]
        lo, hi = (np.clip(coast - accel_step_m, lo, hi), np.clip(coast + accel_step_m, lo, hi))
    return lo, hi


def _next_point(p: CableRobotParams, pose: Array, objective: Objective,
                previous: list[ConfigurationResult], step_m: float, accel_step_m: float | None,
                mode: PlanningMode, w: Array, limits: PlanningLimits) -> ConfigurationResult:
    """Optimise the next point inside its step box, with the previous point's binding
    constraints as the solver's first guess, from the sliders extrapolated at the last step's
    velocity (2 l(k) - l(k-1), clipped into the box) and made to hold the pose: the optimum
    moves smoothly along the path, so this start is nearer to it than l(k) (2.4 instead of
    3.5 SQP iterations a point on the circle)."""
    history = [r.sliders_m for r in previous]
    lo, hi = _step_box(p, history, step_m, accel_step_m)
    guess = history[-1] if len(history) < 2 else np.clip(2.0 * history[-1] - history[-2], lo, hi)
    held = tension_point.hold_pose(p, guess.tolist(), float(pose[0]), float(pose[1]),
                                   lo.tolist(), hi.tolist(), limits.extension_range_m(p),
                                   (float(w[0]), float(w[1])))
    start_m = history[-1] if held is None else np.array(held)
    return optimise_from(p, pose, objective, start_m, mode=mode, lower_m=lo, upper_m=hi,
                         external_force_n=w, limits=limits,
                         active_rows=previous[-1].active_rows)


def plan_velocity_limited(p: CableRobotParams, path_m: ArrayLike, objective: Objective, *,
                          dt_s: float, max_speed_m_s: float,
                          max_accel_m_s2: float | None = None,
                          mode: PlanningMode = PlanningMode.BASE_RECONFIGURATION,
                          base_l2_m: ArrayLike = NOMINAL_BASE_L2_M,
                          start: ConfigurationResult | None = None, n_starts: int = 8,
                          seed: int = 0, external_force_n: ArrayLike = (0.0, 0.0),
                          limits: PlanningLimits = DEFAULT_LIMITS) -> SliderTrajectory:
    """Warm-started optimisation along path_m (n, 2) in m under eq. 11 (and an accel limit).

    start is the configuration at the first point; by default it is optimised there with
    n_starts starts. Each later point starts from the previous sliders extrapolated at the
    last step's velocity, with l1 moved onto the new pose's equilibrium
    (tension_point.hold_pose). Where the acceleration box and the velocity box do not
    overlap, the velocity box wins (see peak_accel_m_s2). Raises
    InfeasiblePlanError at the first point that cannot be held (a velocity limit too low for
    the path, a pose outside the workspace).
    """
    path = np.asarray(path_m, dtype=float)
    w = np.asarray(external_force_n, dtype=float)
    if start is not None and not np.allclose(start.pose_m, path[0]):
        raise ValueError(f"start holds pose {start.pose_m}, not the first path point {path[0]}")
    first = start or optimise_configuration(p, path[0], objective, mode=mode,
                                            base_l2_m=base_l2_m, external_force_n=w,
                                            n_starts=n_starts, seed=seed, limits=limits)
    accel_step = None if max_accel_m_s2 is None else max_accel_m_s2 * dt_s**2
    runs: list[ConfigurationResult] = []
    for index, pose in enumerate(path):
        run = first if index == 0 else _next_point(
            p, pose, objective, runs[-2:], max_speed_m_s * dt_s,
            accel_step, mode, w, limits)
        if not run.feasible:
            raise InfeasiblePlanError(index, pose, run.message)
        runs.append(run)
    return _trajectory("velocity-limited", p, path, np.array([r.sliders_m for r in runs]),
                       [r.converged for r in runs], [r.iterations for r in runs],
                       objective, mode, dt_s, w, limits, max_speed_m_s, max_accel_m_s2)


def plan_raw(p: CableRobotParams, path_m: ArrayLike, objective: Objective, *, dt_s: float,
             mode: PlanningMode = PlanningMode.BASE_RECONFIGURATION,
             base_l2_m: ArrayLike = NOMINAL_BASE_L2_M, n_starts: int = 1, seed: int = 0,
             external_force_n: ArrayLike = (0.0, 0.0),
             limits: PlanningLimits = DEFAULT_LIMITS) -> SliderTrajectory:
    """Per-point optimum along path_m (n, 2) in m, each point from the same cold starts."""
    path = np.asarray(path_m, dtype=float)
    w = np.asarray(external_force_n, dtype=float)
    runs = [optimise_configuration(p, pose, objective, mode=mode, base_l2_m=base_l2_m,
                                   external_force_n=w, n_starts=n_starts, seed=seed,
                                   limits=limits) for pose in path]
    return _trajectory("raw", p, path, np.array([r.sliders_m for r in runs]),
                       [r.converged for r in runs], [r.iterations for r in runs], objective,
                       mode, dt_s, w, limits)


def plan_soft(p: CableRobotParams, path_m: ArrayLike, objective: Objective, *, dt_s: float,
              base_l2_m: ArrayLike = NOMINAL_BASE_L2_M,
              soft_extension_m: float = DEFAULT_SOFT_EXTENSION_M,
              external_force_n: ArrayLike = (0.0, 0.0),
              limits: PlanningLimits = DEFAULT_LIMITS) -> SliderTrajectory:
    """Fixed base, least tension with every extension >= soft_extension_m (m), along path_m.

    objective only evaluates the result (for comparison with the optimised plans). Points the
    fixed base cannot hold inside the limits are marked not converged.
    """
    path = np.asarray(path_m, dtype=float)
    w = np.asarray(external_force_n, dtype=float)
    base = np.broadcast_to(np.asarray(base_l2_m, dtype=float), (len(path), 3))
    line = tension_line(p, base, path, w)
    a_lo, a_hi = line.feasible_range((soft_extension_m, limits.extension_range_m(p)[1]),
                                     *p.slider_travel_m)
    ok = a_lo <= a_hi
    sliders = np.hstack([line.l1_m(np.where(ok, a_lo, 0.0)), base])
    return _trajectory("soft", p, path, sliders, ok, np.zeros(len(path)), objective,
                       PlanningMode.TENSION_ONLY, dt_s, w, limits)
