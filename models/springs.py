"""Non-linear spring elements of the VSA-HD: energy, torque and stiffness as functions of q.

Every element maps its interface angle q (rad) to stored energy E (J), torque dE/dq (N m) and
stiffness d2E/dq2 (N m/rad), elementwise on numpy arrays. Elements are odd (torque(-q) =
-torque(q)) and at rest at q = 0. `travel_rad` bounds the q where the element is defined.

Hyperbolic-sine element (the generic element of the enumeration analysis)
    tau = a sinh(b q),  E = (a / b) (cosh(b q) - 1),  sigma = a b cosh(b q)
so sigma^2 = (a b)^2 + (b tau)^2: the stiffness grows linearly with the torque it carries.

Four-bar linkage with a linear torsion spring (paper Sec. IV-A, Fig. 9)
    Lengths are relative to the ground link O-A (R1 = 1): the input crank of length
    r = R2 / R1 turns about O with the interface angle q, measured from the ray O->A; the rocker
    of length l = L1 / R1 turns about A and carries the torsion spring of rate k at the angle
    beta, measured from the ray O->A continued beyond A; the coupler joins the crank tip B to the
    rocker tip C. All four links are aligned at q = 0 (O, B, A, C in that order: the singular
    position of Sec. III-B), which fixes the coupler length L2 = l + 1 - r. The loop closes
    where |C - B| = L2, i.e. in the triangle A, B, C with sides D = |AB|, l and L2:

        D(q)^2 = 1 + r^2 - 2 r cos q           (law of cosines in O, A, B)
        s = (D + l + L2) / 2                   (half perimeter of A, B, C)

    beta is the direction of A->C. The direction of A->B makes the angle phi with the ray A->O,
    phi = atan2(r sin q, 1 - r cos q); the interior angle of A, B, C at A is psi. On the branch
    the cam keeps (the one that crosses q = 0 smoothly, Sec. III-B) beta = phi_AB - psi with
    phi_AB = pi - phi, so beta = x - phi with x = pi - psi. Heron's half-angle formula gives
    tan(x / 2) = cot(psi / 2) = sqrt(s (s - L2) / ((s - D)(s - l))), and since
    s - L2 = (D - D0) / 2 = 2 r sin^2(q / 2) / (D + D0) with D0 = 1 - r, the signed,
    well-conditioned form is

        x(q) = 2 atan( sin(q / 2) sqrt(2 r s / ((D + D0)(s - D)(s - l))) ),
        beta(q) = x(q) - phi(q).

    Both terms are odd and smooth through q = 0, where beta'(0) = (sqrt(r L2 / l) - r) / D0:
    the cam carries the linkage through the singularity without a kink. (At q = 0 two smooth
    branches cross. The paper's printed beta, arccos((-R1 + R2 cos q) / D) - arccos((L1 (R1 -
    R2) - R1 R2 (1 - cos q)) / (L1 D)), is phi_AB - x: the other branch, measured from A->O,
    -(x + phi) about its rest at pi. Its slope at q = 0 is (sqrt(r L2 / l) + r) / D0 and its
    wind-up to the toggle pi + phi; the branch here winds up only pi - phi and gives the
    smaller minimum stiffness the cam is there for.) Differentiating,
    with D' = r sin q / D,

        phi'  = (r cos q - r^2) / D^2,        phi'' = -r (1 - r^2) sin q / D^4,
        x'    = cos(q / 2) P(D),  P = (D^2 + L2^2 - l^2) sqrt(r (D + D0) / 2)
                                      / (2 D^2 sqrt(s (s - D)(s - l))),
        x''   = -sin(q / 2) P / 2 + cos(q / 2) P Lambda D',
        Lambda = d ln P / dD = 2 D / (D^2 + L2^2 - l^2) + 1 / (2 (D + D0)) - 2 / D
                 - (1 / (4 s) - 1 / (4 (s - D)) + 1 / (4 (s - l))).

    The linkage opens fully (rocker and coupler in line, s = D) at the toggle angle
    cos q_max = (1 + r^2 - (l + L2)^2) / (2 r), which needs l < r. There the crank stalls
    while the rocker still turns: the speed ratio dq/dbeta goes to 0, beta' and the stiffness to
    infinity (Fig. 9), the energy stays finite. With E = k beta^2 / 2:

        torque = dE/dq = k beta beta',   stiffness = d2E/dq2 = k (beta'^2 + beta beta'').

    (The paper's eq. 3 drops the factor beta on beta''; the form above is the derivative.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike

from models.arrays import Array


class SpringElement(Protocol):
    """An odd spring element at rest at q = 0, defined for |q| < travel_rad."""

    @property
    def travel_rad(self) -> float:
        """Largest |q| (rad) where the element is defined."""
        ...

    def energy(self, q: ArrayLike) -> Array:
        """Stored energy (J) at q (rad)."""
        ...

    def torque(self, q: ArrayLike) -> Array:
        """Torque dE/dq (N m) at q (rad)."""
        ...

    def stiffness(self, q: ArrayLike) -> Array:
        """Stiffness d2E/dq2 (N m/rad) at q (rad)."""
        ...

    def torque_and_stiffness(self, q: ArrayLike) -> tuple[Array, Array]:
        """(torque, stiffness) at q in one pass: what an equilibrium solve needs per step."""
        ...


@dataclass(frozen=True)
class SinhSpring:
    """Hyperbolic-sine element tau = a sinh(b q) (a: N m, b: 1/rad), valid to max deflection."""

    torque_scale_nm: float
    rate_per_rad: float
    max_deflection_rad: float

    def __post_init__(self) -> None:
        if min(self.torque_scale_nm, self.rate_per_rad, self.max_deflection_rad) <= 0.0:
            raise ValueError(f"sinh spring needs positive a, b and travel, got {self}")

    @property
    def travel_rad(self) -> float:
        """Maximum deflection (rad)."""
        return self.max_deflection_rad

    def energy(self, q: ArrayLike) -> Array:
        """(a / b)(cosh(b q) - 1) (J)."""
        b = self.rate_per_rad
        return self.torque_scale_nm / b * (np.cosh(b * np.asarray(q, dtype=float)) - 1.0)

    def torque(self, q: ArrayLike) -> Array:
        """a sinh(b q) (N m)."""
        return self.torque_scale_nm * np.sinh(self.rate_per_rad * np.asarray(q, dtype=float))

    def stiffness(self, q: ArrayLike) -> Array:
        """a b cosh(b q) (N m/rad)."""
        b = self.rate_per_rad
        return self.torque_scale_nm * b * np.cosh(b * np.asarray(q, dtype=float))

    def torque_and_stiffness(self, q: ArrayLike) -> tuple[Array, Array]:
        """(a sinh(b q), a b cosh(b q))."""
        return self.torque(q), self.stiffness(q)


@dataclass(frozen=True)
class FourBarSpring:
    """Four-bar linkage (lengths relative to the ground link) loading a linear torsion spring.

    `crank_ratio` r = R2/R1 (input crank), `rocker_ratio` l = L1/R1 (spring rocker), with
    0 < l < r < 1; `torsion_rate_nm_per_rad` k. See the module docstring for the geometry.
    """

    torsion_rate_nm_per_rad: float
    crank_ratio: float
    rocker_ratio: float

    def __post_init__(self) -> None:
        if self.torsion_rate_nm_per_rad <= 0.0:
            raise ValueError(f"torsion rate must be positive, got {self.torsion_rate_nm_per_rad}")
        if not 0.0 < self.rocker_ratio < self.crank_ratio < 1.0:
            raise ValueError("four-bar needs 0 < rocker_ratio < crank_ratio < 1, got "
                             f"{self.rocker_ratio} and {self.crank_ratio}")

    @property
    def coupler_ratio(self) -> float:
        """L2/R1 = l + 1 - r: all links aligned at q = 0."""
        return self.rocker_ratio + 1.0 - self.crank_ratio

    @property
    def travel_rad(self) -> float:
        """Toggle angle q_max (rad) where the linkage opens fully."""
        r, reach = self.crank_ratio, self.rocker_ratio + self.coupler_ratio
        return math.acos((1.0 + r * r - reach * reach) / (2.0 * r))

    def energy(self, q: ArrayLike) -> Array:
        """k beta^2 / 2 (J)."""
        beta = four_bar_angle(self, q)[0]
        return 0.5 * self.torsion_rate_nm_per_rad * beta**2

    def torque(self, q: ArrayLike) -> Array:
        """k beta beta' (N m)."""
        beta, d_beta, _ = four_bar_angle(self, q)
        return self.torsion_rate_nm_per_rad * beta * d_beta

    def stiffness(self, q: ArrayLike) -> Array:
        """k (beta'^2 + beta beta'') (N m/rad)."""
        return self.torque_and_stiffness(q)[1]

    def torque_and_stiffness(self, q: ArrayLike) -> tuple[Array, Array]:
        """(k beta beta', k (beta'^2 + beta beta'')) from one evaluation of the linkage."""
        beta, d_beta, dd_beta = four_bar_angle(self, q)
        k = self.torsion_rate_nm_per_rad
        return k * beta * d_beta, k * (d_beta**2 + beta * dd_beta)


def four_bar_angle(spring: FourBarSpring, q: ArrayLike) -> tuple[Array, Array, Array]:
    """Spring angle beta (rad) and its derivatives beta', beta'' with respect to q (rad).

    NaN beyond the toggle angle (|q| > travel_rad).
    """
    q = np.asarray(q, dtype=float)
    r, l1, l2 = spring.crank_ratio, spring.rocker_ratio, spring.coupler_ratio
    d0 = 1.0 - r
    sin_q, cos_q = np.sin(q), np.cos(q)
    sin_h, cos_h = np.sin(0.5 * q), np.cos(0.5 * q)
    d_sq = 1.0 + r * r - 2.0 * r * cos_q
    d = np.sqrt(d_sq)
    s = 0.5 * (d + l1 + l2)
    with np.errstate(invalid="ignore", divide="ignore"):
        open_gap = np.where(s - d >= 0.0, s - d, np.nan)  # 0 at the toggle, < 0 beyond it
        x = 2.0 * np.arctan(sin_h * np.sqrt(2.0 * r * s / ((d + d0) * open_gap * (s - l1))))
        phi = np.arctan2(r * sin_q, 1.0 - r * cos_q)
        d_phi = (r * cos_q - r * r) / d_sq
        dd_phi = -r * (1.0 - r * r) * sin_q / d_sq**2
        lever = d_sq + l2 * l2 - l1 * l1
        p = lever * np.sqrt(0.5 * r * (d + d0)) / (2.0 * d_sq * np.sqrt(s * open_gap * (s - l1)))
        log_slope = (2.0 * d / lever + 0.5 / (d + d0) - 2.0 / d
                     - 0.25 * (1.0 / s - 1.0 / open_gap + 1.0 / (s - l1)))
        d_x = cos_h * p
        dd_x = -0.5 * sin_h * p + cos_h * p * log_slope * (r * sin_q / d)
    return x - phi, d_x - d_phi, dd_x - dd_phi
