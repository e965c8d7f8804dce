"""Configuration optimisation of the cable robot at one pose (paper eq. 7).

minimise C(K(l)) over the slider positions l subject to P f + w = 0 at the pose, slider travel
and spring extensions inside their limits. Tension-only mode moves the l1 sliders with the base
(l2) fixed; base reconfiguration moves all six. The solver is the planner's own SQP
(models.planning.sqp: damped BFGS, exact QP directions, L1 merit line search, SLSQP's method
and tolerance) on analytic gradients of the cost, of the equilibrium and of the extensions
(models.cable_point.slider_sensitivities, one configuration in plain floats); the result is
then put exactly on the equilibrium line (models.planning.tension_point) and described from
one more evaluation there. Starts are fixed-base equilibria (tension_line) that already hold
the pose: the nominal base first, then the best of a vectorised screening of random ones.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from numpy.typing import ArrayLike

from models import cable_point
from models.arrays import Array
from models.cable_robot import CableRobotParams, stiffness_matrix
from models.planning import tension_point
from models.planning.limits import (
    DEFAULT_LIMITS,
    ConstraintMargins,
    PlanningLimits,
    point_margins,
)
from models.planning.objectives import Objective, eigenvalues_of
from models.planning.sqp import Evaluation, minimise
from models.planning.tension_line import tension_line

NOMINAL_BASE_L2_M: tuple[float, float, float] = (0.18, 0.18, 0.18)   # mid-travel base
_MAX_ITER = 200
_FTOL = 1e-10
_CANDIDATES = 4000           # random feasible configurations screened for multistart starts


class InfeasiblePoseError(ValueError):
    """No configuration found that holds the pose inside the travel and extension limits."""

    def __init__(self, pose_m: Array) -> None:
        self.pose_m = pose_m
        super().__init__(f"no slider configuration holds the pose ({pose_m[0]:.4f}, "
                         f"{pose_m[1]:.4f}) m inside the travel and extension limits")


class PlanningMode(StrEnum):
    """Which sliders the optimiser may move."""

    TENSION_ONLY = "tension-only"                  # l1 only, base l2 fixed
    BASE_RECONFIGURATION = "base-reconfiguration"  # all six


@dataclass(frozen=True)
class ConfigurationResult:
    """An optimised configuration with its stiffness, margins and the inputs that made it."""

    l1_m: Array                  # (3,) slider i1 positions
    l2_m: Array                  # (3,) slider i2 (base) positions
    pose_m: Array                # (2,) end-effector pose held
    stiffness_n_per_m: Array     # (2, 2) K at the pose
    eigenvalues_n_per_m: Array   # (2,) ascending
    tensions_n: Array            # (3,)
    extensions_m: Array          # (3,)
    objective_value: float       # the paper's measure of K (objective.value)
    cost: float                  # what the optimiser minimised
    margins: ConstraintMargins
    converged: bool              # the optimiser reported success
    feasible: bool               # every limit met, recomputed from the final sliders
    iterations: int              # optimiser iterations of the returned run
    active_rows: tuple[int, ...]  # the run's last active inequality rows (SQPResult.active)
    message: str
    start_m: Array               # (6,) l1 then l2 the returned run started from
    objective: Objective
    mode: PlanningMode
    external_force_n: Array      # (2,)
    n_starts: int
    params: CableRobotParams
    limits: PlanningLimits

    @property
    def sliders_m(self) -> Array:
        """All six slider positions (6,) in m: l1 then l2."""
        return np.concatenate([self.l1_m, self.l2_m])


def _free_sliders(mode: PlanningMode) -> int:
    """How many of the six sliders (l1 then l2), from the first, the optimiser moves."""
    return 3 if mode is PlanningMode.TENSION_ONLY else 6


class ConfigurationProblem:
    """Cost and constraints of eq. 7 on the free sliders, all from one evaluation."""

    def __init__(self, p: CableRobotParams, pose_m: Array, objective: Objective, n_free: int,
                 fixed_m: Array, w: Array, limits: PlanningLimits) -> None:
        """n_free: the optimiser moves the first n_free of the six sliders (3: l1, 6: all)."""
        self.p, self.pose, self.objective, self.n_free, self.fixed = (
            p, pose_m, objective, n_free, fixed_m)
        self.fixed_tail: list[float] = fixed_m[n_free:].tolist()   # the sliders not moved
        self.ext_lo, self.ext_hi = limits.extension_range_m(p)
        rates = p.spring_rate_n_per_m
        self.force_scale = len(rates) / math.fsum(rates)   # N -> m of spring: 1 / mean rate
        self.x, self.y = float(pose_m[0]), float(pose_m[1])
        self.wx, self.wy = float(w[0]), float(w[1])

    def sliders(self, z: Array) -> Array:
        """All six slider positions (m) with the free ones set to z."""
        s = self.fixed.copy()
        s[:self.n_free] = z
        return s

    def evaluate(self, z: Array) -> Evaluation:
        """Cost (its gradient in 1/m), equilibrium (in m of spring: N over the mean rate) and
        extension range (m) at z with their Jacobians, in one pass over the cables on the
        one-configuration fast path (models.cable_point), gathered into one array."""
        s = z.tolist() + self.fixed_tail
        sens = cable_point.slider_sensitivities(self.p, (s[0], s[1], s[2]), (s[3], s[4], s[5]),
                                                self.x, self.y)
        cost, d_a, d_b, d_c = self.objective.cost_terms(*sens.stiffness)
        scale, lo, hi = self.force_scale, self.ext_lo, self.ext_hi
        (f0, f1, f2), (f3, f4, f5) = sens.d_force_d_l1, sens.d_force_d_l2
        (e0, e1, e2), (de0, de1, de2) = sens.extensions_m, sens.d_extension_d_l2
        fx, fy = sens.cable_force_n
        table = np.array([   # rows: cost, eq x2, ineq x6; columns: 6 sliders, value
            *[d_a * k00 + d_b * k01 + d_c * k11
              for k00, k01, k11 in (*sens.d_k_d_l1, *sens.d_k_d_l2)], float(cost),
            f0[0] * scale, f1[0] * scale, f2[0] * scale, f3[0] * scale, f4[0] * scale,
            f5[0] * scale, (fx + self.wx) * scale,
            f0[1] * scale, f1[1] * scale, f2[1] * scale, f3[1] * scale, f4[1] * scale,
            f5[1] * scale, (fy + self.wy) * scale,
            # e_i - lower with its gradient: 1 on slider i1, de_i/dl_i2 on slider i2
            1.0, 0.0, 0.0, de0, 0.0, 0.0, e0 - lo,
            0.0, 1.0, 0.0, 0.0, de1, 0.0, e1 - lo,
            0.0, 0.0, 1.0, 0.0, 0.0, de2, e2 - lo,
            # upper - e_i: the negated gradients
            -1.0, -0.0, -0.0, -de0, -0.0, -0.0, hi - e0,
            -0.0, -1.0, -0.0, -0.0, -de1, -0.0, hi - e1,
            -0.0, -0.0, -1.0, -0.0, -0.0, -de2, hi - e2,
        ]).reshape(9, 7)
        n = self.n_free
        return Evaluation(cost=float(cost), gradient=table[0, :n], eq=table[1:3, 6],
                          eq_jacobian=table[1:3, :n], ineq=table[3:, 6],
                          ineq_jacobian=table[3:, :n])


def optimise_from(p: CableRobotParams, pose_m: ArrayLike, objective: Objective,
                  start_m: ArrayLike, *, mode: PlanningMode = PlanningMode.BASE_RECONFIGURATION,
                  lower_m: ArrayLike | None = None, upper_m: ArrayLike | None = None,
                  external_force_n: ArrayLike = (0.0, 0.0),
                  limits: PlanningLimits = DEFAULT_LIMITS, n_starts: int = 1,
                  active_rows: tuple[int, ...] = ()) -> ConfigurationResult:
    """One SQP run from start_m (6,) (l1 then l2, m) inside the box [lower_m, upper_m] (6,).

    The box defaults to the slider travel; trajectories narrow it to the velocity limit. In
    tension-only mode the l2 entries of start_m are the fixed base. The optimiser meets the
    equilibrium only to its tolerance, so its l1 is then moved (by nanometres) onto the exact
    equilibrium line of its base where that stays inside the box and extension range.
    active_rows: the active_rows of a run on a nearby problem in the same mode (the previous
    trajectory point), the solver's guess of the constraints that will bind.
    """
    pose = np.asarray(pose_m, dtype=float)
    w = np.asarray(external_force_n, dtype=float)
    start = np.asarray(start_m, dtype=float)
    n_free = _free_sliders(mode)
    lo = np.full(6, p.slider_travel_m[0]) if lower_m is None else np.asarray(lower_m, float)
    hi = np.full(6, p.slider_travel_m[1]) if upper_m is None else np.asarray(upper_m, float)
    problem = ConfigurationProblem(p, pose, objective, n_free, start, w, limits)
    run = minimise(problem.evaluate, start[:n_free], lo[:n_free], hi[:n_free], ftol=_FTOL,
                   max_iter=_MAX_ITER, active=active_rows)
    solved = problem.sliders(run.z).tolist()
    held = tension_point.hold_pose(p, solved, problem.x, problem.y, lo.tolist(), hi.tolist(),
                                   limits.extension_range_m(p), (float(w[0]), float(w[1])))
    s = solved if held is None else held
    sens = cable_point.slider_sensitivities(p, (s[0], s[1], s[2]), (s[3], s[4], s[5]),
                                            problem.x, problem.y)
    k00, k01, k11 = sens.stiffness
    k = np.array([[k00, k01], [k01, k11]])
    extensions = np.array(sens.extensions_m)
    margins = point_margins(p, s, sens.extensions_m, (sens.cable_force_n[0] + float(w[0]),
                                                      sens.cable_force_n[1] + float(w[1])))
    sliders = np.array(s)
    return ConfigurationResult(
        l1_m=sliders[:3], l2_m=sliders[3:], pose_m=pose, stiffness_n_per_m=k,
        eigenvalues_n_per_m=np.array(eigenvalues_of(k00, k01, k11)),
        tensions_n=np.asarray(p.spring_rate_n_per_m) * extensions,
        extensions_m=extensions, objective_value=objective.value_terms(k00, k01, k11),
        cost=float(objective.cost_terms(k00, k01, k11)[0]), margins=margins,
        converged=run.converged, feasible=bool(margins.satisfied(limits.equilibrium_tol_n)),
        iterations=run.iterations, active_rows=run.active, message=run.message, start_m=start,
        objective=objective, mode=mode, external_force_n=w, n_starts=n_starts, params=p,
        limits=limits)


def feasible_starts(p: CableRobotParams, pose_m: ArrayLike, n: int, *, mode: PlanningMode,
                    base_l2_m: ArrayLike = NOMINAL_BASE_L2_M,
                    external_force_n: ArrayLike = (0.0, 0.0),
                    limits: PlanningLimits = DEFAULT_LIMITS,
                    rng: np.random.Generator | None = None) -> Array:
    """Up to n configurations (m, 6) holding the pose: the nominal base at mid tension first.

    The others draw the base uniformly over the travel (base reconfiguration only) and the
    tension level uniformly over its feasible range on the fixed-base equilibrium line; draws
    that cannot hold the pose inside the limits are dropped.
    """
    rng = np.random.default_rng(0) if rng is None else rng
    base = np.asarray(base_l2_m, dtype=float)
    l2 = np.broadcast_to(base, (n, 3))
    if mode is PlanningMode.BASE_RECONFIGURATION:
        l2 = np.vstack([base, rng.uniform(*p.slider_travel_m, size=(n - 1, 3))])
    line = tension_line(p, l2, pose_m, external_force_n)
    a_lo, a_hi = line.feasible_range(limits.extension_range_m(p), *p.slider_travel_m)
    fraction = np.concatenate([[0.5], rng.uniform(size=n - 1)])
    ok = a_lo <= a_hi
    l1 = line.l1_m(np.where(ok, a_lo + fraction * (a_hi - a_lo), 0.0))
    return np.hstack([l1, l2])[ok]


def screened_starts(p: CableRobotParams, pose_m: ArrayLike, objective: Objective, n: int, *,
                    mode: PlanningMode, base_l2_m: ArrayLike = NOMINAL_BASE_L2_M,
                    external_force_n: ArrayLike = (0.0, 0.0),
                    limits: PlanningLimits = DEFAULT_LIMITS, seed: int = 0) -> Array:
    """n starts (n, 6): the nominal one first, then the lowest-cost of _CANDIDATES random ones.

    The nominal start is left out where it cannot hold the pose; with n = 1 it is the only
    candidate. Screening a vectorised batch costs far less than an optimiser run and puts the
    runs in the good basins of objectives with many local optima (the direction objective).
    """
    candidates = feasible_starts(p, pose_m, _CANDIDATES if n > 1 else 1, mode=mode,
                                 base_l2_m=base_l2_m, external_force_n=external_force_n,
                                 limits=limits, rng=np.random.default_rng(seed))
    if len(candidates) == 0:
        raise InfeasiblePoseError(np.asarray(pose_m, dtype=float))
    cost, _ = objective.cost(stiffness_matrix(p, candidates[:, :3], candidates[:, 3:], pose_m))
    ranked = candidates[1:][np.argsort(cost[1:])]
    return np.vstack([candidates[:1], ranked])[:n]


def optimise_configuration(p: CableRobotParams, pose_m: ArrayLike, objective: Objective, *,
                           mode: PlanningMode = PlanningMode.BASE_RECONFIGURATION,
                           base_l2_m: ArrayLike = NOMINAL_BASE_L2_M,
                           external_force_n: ArrayLike = (0.0, 0.0), n_starts: int = 8,
                           seed: int = 0, limits: PlanningLimits = DEFAULT_LIMITS
                           ) -> ConfigurationResult:
    """Best of n_starts SQP runs at pose_m (2,) in m: feasible runs first, then lowest cost.

    A run that stops short of the optimiser's own tolerance (its line search finding no
    further descent) still counts when its configuration meets every limit.
    """
    starts = screened_starts(p, pose_m, objective, n_starts, mode=mode, base_l2_m=base_l2_m,
                             external_force_n=external_force_n, limits=limits, seed=seed)
    runs = [optimise_from(p, pose_m, objective, start, mode=mode,
                          external_force_n=external_force_n, limits=limits,
                          n_starts=len(starts)) for start in starts]
    return min(runs, key=lambda r: (not r.feasible, r.cost))
