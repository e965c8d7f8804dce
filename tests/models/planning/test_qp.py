"""The dual active-set QP against the optimality conditions of random convex problems."""

from __future__ import annotations

import numpy as np
import pytest

from models.planning.qp import solve_qp

TOL = 1e-8


def random_problem(rng: np.random.Generator) -> tuple:
    """A feasible strictly convex QP (rows feasible at a random point) and a random guess."""
    n = int(rng.integers(1, 7))
    n_eq = int(rng.integers(0, min(3, n)))
    n_in = int(rng.integers(0, 15))
    a = rng.normal(size=(n, n))
    hessian = a @ a.T + 0.1 * np.eye(n)
    normals = rng.normal(size=(n_eq + n_in, n))
    rhs = normals @ rng.normal(size=n) - np.concatenate([np.zeros(n_eq),
                                                         rng.uniform(0, 1, n_in)])
    guess = tuple(int(j) for j in rng.choice(np.arange(n_eq, n_eq + n_in),
                                             size=min(n_in, int(rng.integers(0, 4))),
                                             replace=False))
    return hessian, 5.0 * rng.normal(size=n), normals, rhs, n_eq, guess


@pytest.mark.parametrize("seed", range(4))
def test_solutions_meet_the_kkt_conditions_with_or_without_a_guess(seed) -> None:
    rng = np.random.default_rng(seed)
    for _ in range(300):
        hessian, g, normals, rhs, n_eq, guess = random_problem(rng)
        for start in (guess, ()):
            solution = solve_qp(np.linalg.inv(hessian), g, normals, rhs, n_eq, guess=start)
            assert solution is not None
            d, lam = solution.step, solution.multipliers
            slack = normals @ d - rhs
            np.testing.assert_allclose(hessian @ d + g, normals.T @ lam, atol=TOL)
            np.testing.assert_allclose(slack[:n_eq], 0.0, atol=TOL)
            assert np.all(slack[n_eq:] > -TOL) and np.all(lam[n_eq:] >= -TOL)
            np.testing.assert_allclose(lam[n_eq:] * slack[n_eq:], 0.0, atol=TOL)
            assert set(solution.active) == {j for j in range(n_eq, len(rhs)) if lam[j] > 0.0}


def test_active_bound_and_equality_give_the_known_minimiser() -> None:
    """min (x - 2)^2 + (y - 2)^2 s.t. x + y = 1, x >= 0.8: the bound holds, x = 0.8."""
    solution = solve_qp(np.eye(2) / 2.0, np.array([-4.0, -4.0]),
                        np.array([[1.0, 1.0], [1.0, 0.0]]), np.array([1.0, 0.8]), 1)
    assert solution is not None
    np.testing.assert_allclose(solution.step, [0.8, 0.2], atol=1e-14)
    assert solution.active == (1,)
    np.testing.assert_allclose(solution.multipliers, [-3.6, 1.2], atol=1e-12)


def test_infeasible_rows_are_reported() -> None:
    """x >= 1 and -x >= 0 cannot both hold."""
    assert solve_qp(np.eye(1), np.zeros(1), np.array([[1.0], [-1.0]]),
                    np.array([1.0, 0.0]), 0) is None
