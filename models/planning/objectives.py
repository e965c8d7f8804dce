"""Stiffness objectives of the configuration optimisation (paper eqs. 8-10).

Each objective gives the paper's measure (`value`) and a smooth cost to minimise with its gradient
with respect to the entries of K (`cost`), vectorised over leading axes. For a symmetric 2x2
K = [[a, b], [b, c]] the eigen-quantities have closed forms in the invariants
tr = a + c, det = a c - b^2 and R = lambda_max - lambda_min = sqrt((a - c)^2 + 4 b^2), which
is what makes analytic gradients cheap. Gradients G are returned as (..., 2, 2) arrays with
dcost = sum_jk G_jk dK_jk for symmetric dK (the off-diagonal part split equally).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Literal, Protocol, TypeVar

import numpy as np
from numpy.typing import ArrayLike

from models.arrays import Array

Num = TypeVar("Num", float, Array)
"""A float or an array of them: the objectives' arithmetic works on both."""


class Objective(Protocol):
    """A stiffness criterion C(K): its reported value and a smooth cost to minimise."""

    @property
    def name(self) -> str:
        """The criterion's name in reports (e.g. "isotropy")."""

    def value(self, k: ArrayLike) -> Array:
        """The paper's measure of K (..., 2, 2) in N/m."""

    def value_terms(self, a: float, b: float, c: float) -> float:
        """value of one K = [[a, b], [b, c]] in closed form: the planner's per point, where
        a numpy eigen-decomposition of a 2x2 cost more than the rest of the result."""

    def cost(self, k: ArrayLike) -> tuple[Array, Array]:
        """Cost to minimise (...,) and its gradient with respect to K (..., 2, 2)."""

    def cost_terms(self, a: Num, b: Num, c: Num) -> tuple[Num, Num, Num, Num]:
        """The cost and its derivatives with respect to a, b (both off-diagonals) and c of
        K = [[a, b], [b, c]]: plain arithmetic, so floats (one configuration, fast) or
        arrays (a batch) alike."""


def _entries(k: ArrayLike) -> tuple[Array, Array, Array]:
    k = np.asarray(k, dtype=float)
    return k[..., 0, 0], 0.5 * (k[..., 0, 1] + k[..., 1, 0]), k[..., 1, 1]


def eigenvalues_of(a: float, b: float, c: float) -> tuple[float, float]:
    """Eigenvalues (ascending) of K = [[a, b], [b, c]]: centre -+ half the spread R."""
    centre, radius = 0.5 * (a + c), math.hypot(0.5 * (a - c), b)
    return centre - radius, centre + radius


def _gradient(d_a: Array, d_b: Array, d_c: Array) -> Array:
    """Assemble G from the derivatives with respect to a, b (both off-diagonals) and c."""
    half = 0.5 * d_b
    return np.stack([np.stack([d_a, half], axis=-1), np.stack([half, d_c], axis=-1)], axis=-2)


def _cost(objective: Objective, k: ArrayLike) -> tuple[Array, Array]:
    """An objective's cost (...,) and its gradient G (..., 2, 2) from its cost_terms."""
    cost, d_a, d_b, d_c = objective.cost_terms(*_entries(k))
    return cost, _gradient(d_a, d_b, d_c)


@dataclass(frozen=True)
class Isotropy:
    """Isotropic stiffness (eq. 8): value lambda_max / lambda_min, 1 when the ellipse is round.

    The cost is s^2 = ((lambda_max - lambda_min)/(lambda_max + lambda_min))^2 = R^2/tr^2, a
    monotone function of the ratio (ratio = (1 + s)/(1 - s)) that stays smooth at the optimum
    where the ratio itself has a kink.
    """

    name: ClassVar[str] = "isotropy"

    def value(self, k: ArrayLike) -> Array:
        """lambda_max / lambda_min (...,) of K (..., 2, 2)."""
        lam = np.linalg.eigvalsh(np.asarray(k, dtype=float))
        return lam[..., 1] / lam[..., 0]

    def value_terms(self, a: float, b: float, c: float) -> float:
        """lambda_max / lambda_min of K = [[a, b], [b, c]]."""
        low, high = eigenvalues_of(a, b, c)
        return high / low

    def cost(self, k: ArrayLike) -> tuple[Array, Array]:
        """s^2 (...,) and its gradient with respect to K (..., 2, 2) in m/N."""
        return _cost(self, k)

    def cost_terms(self, a: Num, b: Num, c: Num) -> tuple[Num, Num, Num, Num]:
        """s^2 and its derivatives (m/N) with respect to a, b and c."""
        tr = a + c
        r2 = (a - c) ** 2 + 4.0 * b * b
        s2 = r2 / tr**2
        d_tr = -2.0 * s2 / tr
        return s2, 2.0 * (a - c) / tr**2 + d_tr, 8.0 * b / tr**2, -2.0 * (a - c) / tr**2 + d_tr


@dataclass(frozen=True)
class Direction:
    """Directional stiffness (eq. 9): value |v^T u| for the chosen principal axis v of K.

    The paper aligns the major axis (eigenvector of the larger eigenvalue) with a desired unit
    direction u by optimising |v^T u|; here it is maximised, so axis="major" turns the stiffest
    direction towards u and axis="minor" the softest (the paper's Fig. 6, major axis
    perpendicular to the travel, is axis="major" with u normal to the path, or axis="minor"
    with u along it). The cost -cos 2(theta - phi) = 1 - 2 (v^T u)^2 is smooth wherever K is
    not isotropic, with theta, phi the angles of v and u. The value 1 is also reached by nearly
    round ellipses, whose axes turn freely: read it beside the eigenvalue ratio.
    """

    direction: tuple[float, float] = (1.0, 0.0)
    axis: Literal["major", "minor"] = "major"
    name: ClassVar[str] = "direction"

    def __post_init__(self) -> None:
        if self.axis not in ("major", "minor"):
            raise ValueError(f"axis must be 'major' or 'minor', not {self.axis!r}")
        if np.hypot(*self.direction) == 0.0:
            raise ValueError("direction must be a non-zero vector")

    def _unit(self) -> tuple[float, float]:
        """The desired direction as a unit vector."""
        norm = math.hypot(*self.direction)
        return self.direction[0] / norm, self.direction[1] / norm

    def value(self, k: ArrayLike) -> Array:
        """|v^T u| (...,) for the chosen principal axis v of K (..., 2, 2)."""
        _, vec = np.linalg.eigh(np.asarray(k, dtype=float))
        v = vec[..., :, 1 if self.axis == "major" else 0]
        return np.abs(v @ np.array(self._unit()))

    def value_terms(self, a: float, b: float, c: float) -> float:
        """|v^T u| of K = [[a, b], [b, c]], the major axis at angle 1/2 atan2(2 b, a - c)."""
        ux, uy = self._unit()
        theta = 0.5 * math.atan2(2.0 * b, a - c)
        cos, sin = math.cos(theta), math.sin(theta)
        return abs(cos * ux + sin * uy) if self.axis == "major" else abs(cos * uy - sin * ux)

    def cost(self, k: ArrayLike) -> tuple[Array, Array]:
        """1 - 2 (v^T u)^2 (...,) and its gradient with respect to K (..., 2, 2) in m/N."""
        return _cost(self, k)

    def cost_terms(self, a: Num, b: Num, c: Num) -> tuple[Num, Num, Num, Num]:
        """1 - 2 (v^T u)^2 and its derivatives (m/N) with respect to a, b and c."""
        ux, uy = self._unit()
        cos2, sin2 = ux * ux - uy * uy, 2.0 * ux * uy
        sign = -1.0 if self.axis == "major" else 1.0
        r = ((a - c) ** 2 + 4.0 * b * b) ** 0.5
        h = ((a - c) * cos2 + 2.0 * b * sin2) / r          # cos 2(theta_major - phi)
        dh_da = cos2 / r - h * (a - c) / r**2
        dh_db = 2.0 * sin2 / r - h * 4.0 * b / r**2
        return sign * h, sign * dh_da, sign * dh_db, -sign * dh_da


@dataclass(frozen=True)
class MaxStiffness:
    """Maximum stiffness (eq. 10): value lambda1^2 lambda2^2 / (lambda1^2 + lambda2^2) in (N/m)^2.

    Written as det(K)^2 / |K|_F^2, which needs no eigen-decomposition. The cost is minus the
    value over reference_n_per_m^2, so that it is of order one for the optimiser.
    """

    reference_n_per_m: float = 100.0
    name: ClassVar[str] = "max-stiffness"

    def value(self, k: ArrayLike) -> Array:
        """lambda1^2 lambda2^2 / (lambda1^2 + lambda2^2) (...,) in (N/m)^2 of K (..., 2, 2)."""
        lam2 = np.linalg.eigvalsh(np.asarray(k, dtype=float)) ** 2
        return lam2[..., 0] * lam2[..., 1] / (lam2[..., 0] + lam2[..., 1])

    def value_terms(self, a: float, b: float, c: float) -> float:
        """lambda1^2 lambda2^2 / (lambda1^2 + lambda2^2) in (N/m)^2 of K = [[a, b], [b, c]]."""
        low, high = eigenvalues_of(a, b, c)
        return low**2 * high**2 / (low**2 + high**2)

    def cost(self, k: ArrayLike) -> tuple[Array, Array]:
        """-value / reference^2 (...,) and its gradient with respect to K (..., 2, 2) in m/N."""
        return _cost(self, k)

    def cost_terms(self, a: Num, b: Num, c: Num) -> tuple[Num, Num, Num, Num]:
        """-value / reference^2 and its derivatives (m/N) with respect to a, b and c."""
        det = a * c - b * b
        fro2 = a * a + 2.0 * b * b + c * c
        scale = -1.0 / self.reference_n_per_m**2
        q = det**2 / fro2
        d_det = 2.0 * det / fro2
        d_fro = -q / fro2
        return (scale * q, scale * (d_det * c + d_fro * 2.0 * a),
                scale * (d_det * -2.0 * b + d_fro * 4.0 * b), scale * (d_det * a + d_fro * 2.0 * c))
