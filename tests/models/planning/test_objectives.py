"""Stiffness objectives: paper measures and analytic cost gradients."""

from __future__ import annotations

import numpy as np
import pytest

from models.planning.objectives import Direction, Isotropy, MaxStiffness

OBJECTIVES = [Isotropy(), Direction((0.6, 0.8)), Direction((1.0, -1.0), "minor"),
              MaxStiffness()]


def stiffness_samples(n: int, seed: int = 0) -> np.ndarray:
    """Random symmetric positive definite 2x2 matrices (n, 2, 2) in the robot's range (N/m)."""
    rng = np.random.default_rng(seed)
    angle = rng.uniform(0, np.pi, n)
    lam = rng.uniform(40.0, 160.0, size=(n, 2))
    rot = np.stack([np.stack([np.cos(angle), -np.sin(angle)], -1),
                    np.stack([np.sin(angle), np.cos(angle)], -1)], -2)
    return rot @ (lam[..., None] * np.eye(2)) @ np.swapaxes(rot, -1, -2)


def rotation(deg: float) -> np.ndarray:
    a = np.deg2rad(deg)
    return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


@pytest.mark.parametrize("objective", OBJECTIVES, ids=lambda o: repr(o))
def test_cost_gradient_matches_finite_differences(objective) -> None:
    k = stiffness_samples(50)
    _, grad = objective.cost(k)
    h = 1e-5
    for dk in (np.array([[1.0, 0.0], [0.0, 0.0]]), np.array([[0.0, 1.0], [1.0, 0.0]]),
               np.array([[0.0, 0.0], [0.0, 1.0]])):
        numeric = (objective.cost(k + h * dk)[0] - objective.cost(k - h * dk)[0]) / (2 * h)
        np.testing.assert_allclose((grad * dk).sum(axis=(-1, -2)), numeric, rtol=1e-6,
                                   atol=1e-10)


def test_isotropy_value_is_the_eigenvalue_ratio_and_cost_is_monotone_in_it() -> None:
    k = stiffness_samples(100)
    lam = np.linalg.eigvalsh(k)
    ratio = Isotropy().value(k)
    np.testing.assert_allclose(ratio, lam[:, 1] / lam[:, 0])
    s = np.sqrt(Isotropy().cost(k)[0])
    np.testing.assert_allclose((1 + s) / (1 - s), ratio, rtol=1e-12)
    assert Isotropy().value(np.diag([5.0, 5.0])) == pytest.approx(1.0)


def test_direction_value_is_the_alignment_of_the_chosen_axis() -> None:
    k = rotation(30.0) @ np.diag([200.0, 50.0]) @ rotation(30.0).T     # major axis at 30 deg
    along = (np.cos(np.deg2rad(30.0)), np.sin(np.deg2rad(30.0)))
    assert Direction(along).value(k) == pytest.approx(1.0)
    assert Direction(along, "minor").value(k) == pytest.approx(0.0, abs=1e-12)
    assert Direction((1.0, 0.0)).value(k) == pytest.approx(np.cos(np.deg2rad(30.0)))
    for objective in (Direction((0.3, -0.7)), Direction((0.3, -0.7), "minor")):
        cost, _ = objective.cost(k)
        assert objective.value(k) ** 2 == pytest.approx((1.0 - cost) / 2.0)


def test_direction_rejects_bad_arguments() -> None:
    with pytest.raises(ValueError, match="axis"):
        Direction((1.0, 0.0), "largest")
    with pytest.raises(ValueError, match="non-zero"):
        Direction((0.0, 0.0))


def test_max_stiffness_is_paper_eq10() -> None:
    k = stiffness_samples(100)
    lam = np.linalg.eigvalsh(k)
    expected = lam[:, 0] ** 2 * lam[:, 1] ** 2 / (lam[:, 0] ** 2 + lam[:, 1] ** 2)
    np.testing.assert_allclose(MaxStiffness().value(k), expected, rtol=1e-12)
    np.testing.assert_allclose(MaxStiffness(reference_n_per_m=10.0).cost(k)[0], -expected / 100)


@pytest.mark.parametrize("objective", [*OBJECTIVES, Direction((0.3, 1.0), "major")],
                         ids=lambda o: repr(o))
def test_value_terms_is_the_value_in_closed_form(objective) -> None:
    """The planner's per-point closed form gives value to rounding on random K."""
    k = stiffness_samples(2000, seed=3)
    closed = [objective.value_terms(float(m[0, 0]), float(m[0, 1]), float(m[1, 1])) for m in k]
    np.testing.assert_allclose(closed, objective.value(k), rtol=1e-12, atol=1e-12)
