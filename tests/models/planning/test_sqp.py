"""The SQP solver on small problems with known optima."""

from __future__ import annotations

import numpy as np
import pytest

from models.planning.sqp import Evaluation, minimise

HS71_OPTIMUM = np.array([1.0, 4.74299964, 3.82114998, 1.37940829])
HS71_COST = 17.0140173


def hs71(z: np.ndarray) -> Evaluation:
    """Hock-Schittkowski problem 71: an equality, an inequality and a bound active at the
    optimum (x1 = 1)."""
    x1, x2, x3, x4 = z
    return Evaluation(
        cost=float(x1 * x4 * (x1 + x2 + x3) + x3),
        gradient=np.array([x4 * (2 * x1 + x2 + x3), x1 * x4, x1 * x4 + 1, x1 * (x1 + x2 + x3)]),
        eq=np.array([z @ z - 40.0]), eq_jacobian=2.0 * z[None, :],
        ineq=np.array([x1 * x2 * x3 * x4 - 25.0]),
        ineq_jacobian=np.array([[x2 * x3 * x4, x1 * x3 * x4, x1 * x2 * x4, x1 * x2 * x3]]))


@pytest.mark.parametrize("start", [(1.0, 5.0, 5.0, 1.0), (5.0, 5.0, 5.0, 5.0),
                                   (3.0, 1.0, 4.0, 2.0)],
                         ids=["feasible-start", "infeasible-start", "far-start"])
def test_hs71_reaches_the_known_optimum(start) -> None:
    run = minimise(hs71, np.array(start), np.ones(4), np.full(4, 5.0))
    assert run.converged, run.message
    np.testing.assert_allclose(run.z, HS71_OPTIMUM, atol=1e-7)
    assert run.evaluation.cost == pytest.approx(HS71_COST, abs=1e-6)
    assert abs(run.evaluation.eq[0]) < 1e-9 and run.evaluation.ineq[0] > -1e-9
    assert 0 < run.iterations < 20 and run.evaluations >= run.iterations


def test_inconsistent_linearisation_is_relaxed() -> None:
    """min x s.t. x^2 = 1 from x = 0, where the linearised equality 0 d = 1 has no solution."""
    def problem(z: np.ndarray) -> Evaluation:
        return Evaluation(float(z[0]), np.ones(1), np.array([z[0] ** 2 - 1.0]),
                          np.array([[2.0 * z[0]]]), np.zeros(0), np.zeros((0, 1)))
    run = minimise(problem, np.zeros(1), np.full(1, -5.0), np.full(1, 5.0))
    assert run.converged, run.message
    np.testing.assert_allclose(run.z, [-1.0], atol=1e-9)


def test_bounds_alone_and_the_start_clipped_into_them() -> None:
    """min (x - 3)^2 + (y + 1)^2 over [0, 2] x [0, 2], from outside the box: (2, 0)."""
    def problem(z: np.ndarray) -> Evaluation:
        return Evaluation(float((z[0] - 3) ** 2 + (z[1] + 1) ** 2),
                          np.array([2 * (z[0] - 3), 2 * (z[1] + 1)]), np.zeros(0),
                          np.zeros((0, 2)), np.zeros(0), np.zeros((0, 2)))
    run = minimise(problem, np.array([-4.0, 9.0]), np.zeros(2), np.full(2, 2.0))
    assert run.converged
    np.testing.assert_allclose(run.z, [2.0, 0.0], atol=1e-12)


def test_iteration_limit_is_reported() -> None:
    run = minimise(hs71, np.array([1.0, 5.0, 5.0, 1.0]), np.ones(4), np.full(4, 5.0),
                   max_iter=1)
    assert not run.converged and run.iterations == 1
    assert run.message == "iteration limit reached"
