"""Sequential quadratic programming for small smooth problems: the configuration planner's solver.

minimise f(z) over z in R^n subject to c_eq(z) = 0, c_in(z) >= 0 and lower <= z <= upper, from
one callback giving f, the constraints and all their first derivatives. The method is the one
of SLSQP (Kraft 1988), which the planner used before, on numpy and without its generic
wrapper, whose argument handling cost more than the problem itself at a few variables:
- a BFGS estimate of the Lagrangian's Hessian from the identity, with Powell's damping so that
  it stays positive definite, kept with its inverse (which the QP method takes);
- the search direction from the quadratic model under the linearised constraints and the box,
  solved exactly (models.planning.qp); if they are inconsistent, from the problem relaxed
  towards the current point, as SLSQP does;
- an L1 merit function f + sum mu_j |violation_j| with multiplier-based weights and a
  backtracking line search (quadratic interpolation, step ratio at least 0.1, 10 tries);
- success when the step changes f by less than ftol with the constraints met to ftol, or
  when the first-order optimality measure |g^T d| + sum |lambda_j c_j| is below ftol.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from models.arrays import Array
from models.planning.qp import QPSolution, solve_qp

_ARMIJO = 0.1          # accepted merit decrease, as a fraction of the predicted one
_MIN_STEP_RATIO = 0.1  # smallest step reduction per line-search try
_LINE_TRIES = 10
_MAX_RESETS = 5        # Hessian resets to the identity before giving up
_RELAXATION_WEIGHT = 100.0  # curvature on the relaxation variable of an inconsistent QP
_WEIGHT_MARGIN = 1.1   # merit weights over |multipliers|, so that restoring steps lower the merit


@dataclass(frozen=True)
class Evaluation:
    """Everything the solver needs at one point: f, c_eq, c_in and their derivatives."""

    cost: float
    gradient: Array       # (n,)
    eq: Array             # (m_eq,) c_eq, wanted 0
    eq_jacobian: Array    # (m_eq, n)
    ineq: Array           # (m_in,) c_in, wanted >= 0
    ineq_jacobian: Array  # (m_in, n)

    def violations(self) -> Array:
        """|c_eq| then max(-c_in, 0): how far each constraint is from holding."""
        return np.abs(np.concatenate((self.eq, np.minimum(self.ineq, 0.0))))

    def lagrangian_gradient(self, multipliers: Array) -> Array:
        """grad f - J^T multipliers (n,) over the equality then inequality rows."""
        n_eq = len(self.eq)
        return (self.gradient - multipliers[:n_eq] @ self.eq_jacobian
                - multipliers[n_eq:] @ self.ineq_jacobian)


@dataclass(frozen=True)
class SQPResult:
    """Where the solver stopped, with its evaluation there and why it stopped."""

    z: Array
    evaluation: Evaluation
    converged: bool
    iterations: int        # search directions taken
    evaluations: int
    active: tuple[int, ...]  # the last QP's active inequality rows: a guess for a nearby run
    message: str


def minimise(evaluate: Callable[[Array], Evaluation], z0: Array, lower: Array, upper: Array,
             *, ftol: float = 1e-10, max_iter: int = 100,
             active: tuple[int, ...] = ()) -> SQPResult:
    """Minimise f from z0 (clipped into [lower, upper]) under the constraints of evaluate.

    active guesses the first QP's active inequality rows (numbered after the equalities: the
    c_in rows, then the lower bounds, then the upper bounds), as SQPResult.active of a run on
    a nearby problem gives them.
    """
    z = np.minimum(np.maximum(z0, lower), upper)
    at = evaluate(z)
    n_evaluations, resets = 1, 0
    hessian = inverse = np.eye(len(z))
    weights = np.zeros(len(at.eq) + len(at.ineq))
    violations = at.violations()
    rows = _QPRows(len(at.eq), len(at.ineq), len(z))
    active = tuple(j for j in active if j < len(rows.rhs))
    for iteration in range(max_iter):
        direction = _search_direction(at, z, inverse, lower, upper, rows, active)
        if direction is None:
            return SQPResult(z, at, False, iteration, n_evaluations, active,
                             "no search direction: the linearised constraints are "
                             "inconsistent even relaxed")
        d, multipliers, relaxed_by, active = direction
        slope = float(at.gradient @ d)
        multiplier_sizes = np.abs(multipliers)
        optimality = abs(slope) + float(multiplier_sizes @ rows.constraint_sizes)
        if optimality < ftol and violations.sum() < ftol:
            return SQPResult(z, at, True, iteration, n_evaluations, active,
                             "optimality and constraint violation below ftol")
        wanted = _WEIGHT_MARGIN * multiplier_sizes
        weights = np.maximum(wanted, 0.5 * (weights + wanted))
        penalty = float(weights @ violations)
        merit0 = at.cost + penalty
        merit_slope = slope - penalty * relaxed_by
        if merit_slope >= 0.0:
            resets += 1
            if resets > _MAX_RESETS:
                return SQPResult(z, at, False, iteration, n_evaluations, active,
                                 "positive directional derivative for the line search")
            hessian = inverse = np.eye(len(z))
            continue
        ratio = 1.0
        for tries in range(1, _LINE_TRIES + 2):
            trial = np.minimum(np.maximum(z + ratio * d, lower), upper)
            trial_at = evaluate(trial)
            trial_violations = trial_at.violations()
            n_evaluations += 1
            change = trial_at.cost + float(weights @ trial_violations) - merit0
            if change <= _ARMIJO * ratio * merit_slope or tries > _LINE_TRIES:
                break
            ratio *= max(ratio * merit_slope / (2.0 * (ratio * merit_slope - change)),
                         _MIN_STEP_RATIO)
        step = trial - z
        if (trial_violations.sum() < ftol
                and (abs(trial_at.cost - at.cost) < ftol or math.sqrt(step @ step) < ftol)):
            return SQPResult(trial, trial_at, True, iteration + 1, n_evaluations, active,
                             "change of f and constraint violation below ftol")
        hessian, inverse = _damped_bfgs(hessian, inverse, step,
                                        trial_at.lagrangian_gradient(multipliers)
                                        - at.lagrangian_gradient(multipliers))
        z, at, violations = trial, trial_at, trial_violations
    return SQPResult(z, at, False, max_iter, n_evaluations, active, "iteration limit reached")


class _QPRows:
    """The QP's constraint rows N d >= b (equalities first, then c_in, then the box as I and
    -I), kept in preallocated arrays whose constraint part each iteration overwrites: at a
    few variables, building them afresh cost more than the arithmetic."""

    def __init__(self, n_eq: int, n_in: int, n: int) -> None:
        self.n_eq, self.n_c, self.n = n_eq, n_eq + n_in, n
        self.normals = np.zeros((self.n_c + 2 * n, n))
        np.fill_diagonal(self.normals[self.n_c:self.n_c + n], 1.0)
        np.fill_diagonal(self.normals[self.n_c + n:], -1.0)
        self.rhs = np.zeros(self.n_c + 2 * n)

    @property
    def constraint_sizes(self) -> Array:
        """|c_eq| then |c_in| (m_eq + m_in,) at the point last set."""
        return np.abs(self.rhs[:self.n_c])

    def set(self, at: Evaluation, z: Array, lower: Array, upper: Array) -> None:
        """The rows linearised at z with evaluation at, for the box [lower, upper]."""
        n_eq, n_c, n = self.n_eq, self.n_c, self.n
        self.normals[:n_eq] = at.eq_jacobian
        self.normals[n_eq:n_c] = at.ineq_jacobian
        np.negative(at.eq, out=self.rhs[:n_eq])
        np.negative(at.ineq, out=self.rhs[n_eq:n_c])
        np.subtract(lower, z, out=self.rhs[n_c:n_c + n])
        np.subtract(z, upper, out=self.rhs[n_c + n:])


def _search_direction(at: Evaluation, z: Array, inverse_hessian: Array, lower: Array,
                      upper: Array, rows: _QPRows,
                      guess: tuple[int, ...]) -> tuple[Array, Array, float, tuple[int, ...]] | None:
    """Step d, constraint multipliers, the fraction 1 - delta of the linearised violation it
    removes (1 unless the QP had to be relaxed) and the QP's active rows, from the guess of
    the previous iteration; None if even the relaxed QP fails. rows: set here, at z."""
    n, n_eq = len(z), len(at.eq)
    rows.set(at, z, lower, upper)
    normals, rhs = rows.normals, rows.rhs
    solution = solve_qp(inverse_hessian, at.gradient, normals, rhs, n_eq, guess=guess)
    if solution is not None:
        return solution.step, solution.multipliers[:n_eq + len(at.ineq)], 1.0, solution.active
    relaxed = _relaxed_qp(at, inverse_hessian, normals, rhs, n_eq)
    if relaxed is None:
        return None
    delta = float(relaxed.step[n])
    return relaxed.step[:n], relaxed.multipliers[:n_eq + len(at.ineq)], 1.0 - delta, ()


def _relaxed_qp(at: Evaluation, inverse_hessian: Array, normals: Array, rhs: Array,
                n_eq: int) -> QPSolution | None:
    """The QP with its equality and violated inequality rows asking only for a fraction
    1 - delta of the linearised correction, delta in [0, 1] penalised: d = 0, delta = 1 is
    always feasible, so this QP always has a solution in exact arithmetic."""
    n, n_c = len(inverse_hessian), n_eq + len(at.ineq)
    augmented_inverse = np.zeros((n + 1, n + 1))
    augmented_inverse[:n, :n] = inverse_hessian
    augmented_inverse[n, n] = 1.0 / _RELAXATION_WEIGHT
    constraint_values = np.concatenate([at.eq, np.minimum(at.ineq, 0.0)])
    relaxation_column = np.concatenate([-constraint_values, np.zeros(len(rhs) - n_c)])
    unit = np.zeros((2, n + 1))
    unit[0, n], unit[1, n] = 1.0, -1.0
    augmented_normals = np.vstack([np.column_stack([normals, relaxation_column]), unit])
    augmented_rhs = np.concatenate([rhs, [0.0, -1.0]])
    return solve_qp(augmented_inverse, np.append(at.gradient, 0.0), augmented_normals,
                    augmented_rhs, n_eq)


def _damped_bfgs(hessian: Array, inverse: Array, step: Array, gradient_change: Array
                 ) -> tuple[Array, Array]:
    """BFGS update of the Lagrangian Hessian estimate and of its inverse, damped (Powell) to
    stay positive definite when the curvature along the step is small or negative."""
    b_step = hessian @ step
    curvature = float(step @ b_step)
    if curvature <= 0.0:
        return hessian, inverse
    y = gradient_change
    sy = float(step @ y)
    if sy < 0.2 * curvature:
        theta = 0.8 * curvature / (curvature - sy)
        y = theta * y + (1.0 - theta) * b_step
        sy = 0.2 * curvature
    inverse_y = inverse @ y
    across = step[:, None] * (inverse_y / sy)     # outer products by broadcasting: np.outer
    return (hessian + (y / sy)[:, None] * y - (b_step / curvature)[:, None] * b_step,
            inverse - across - across.T
            + (1.0 + float(y @ inverse_y) / sy) / sy * (step[:, None] * step))
