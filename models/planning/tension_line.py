"""Fixed-base equilibria in closed form: the line of l1 settings that hold a pose.

With the l2 sliders (the base) fixed and the end-effector held at x, the directions u_i and
distances d_i are fixed, so equilibrium P f = -w is linear in the tensions and the tensions are
linear in l1 (f_i = k_i (l_i1 + l_i2 + d_i - l0_i) while taut). The solutions form a line:
f = f_p + a n with f_p = -P^T (P P^T)^-1 w the least-norm particular solution and
n = (u2 x u3, u3 x u1, u1 x u2) the internal-tension null vector of P (all positive when x is
inside the pulley triangle, i.e. under force closure). Used for the soft (minimum-tension)
trajectory and for feasible optimiser starts. Vectorised over leading axes; SI units (one
configuration at a time, with the step that holds a pose: models.planning.tension_point).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from models.arrays import Array
from models.cable_robot import CableRobotParams, l1_for_extensions, pulling_map


@dataclass(frozen=True)
class TensionLine:
    """Spring extensions e(a) = base + a direction (m) that hold the pose; l1 = e + l1_offset.

    direction is scaled to a largest magnitude of 1: a is the change, in m, of the
    most-changing spring extension.
    """

    base_extension_m: Array      # (..., 3) extensions of the least-norm tensions
    direction: Array             # (..., 3) n_i / k_i scaled to a largest magnitude of 1
    l1_offset_m: Array           # (..., 3) l1 at zero extension, l0 - l2 - d

    def extensions_m(self, a: ArrayLike) -> Array:
        """Spring extensions (..., 3) in m at line parameter a (...,) in m."""
        return self.base_extension_m + np.asarray(a, dtype=float)[..., None] * self.direction

    def l1_m(self, a: ArrayLike) -> Array:
        """Slider i1 positions (..., 3) in m at line parameter a (...,) in m."""
        return self.extensions_m(a) + self.l1_offset_m

    def nearest(self, l1_m: ArrayLike) -> Array:
        """Line parameter (...,) in m of the point whose l1 is closest to l1_m (..., 3)."""
        gap = np.asarray(l1_m, dtype=float) - self.l1_m(np.zeros(self.direction.shape[:-1]))
        return np.einsum("...i,...i->...", gap, self.direction) / np.einsum(
            "...i,...i->...", self.direction, self.direction)

    def feasible_range(self, extension_range_m: tuple[float, float], l1_lower_m: ArrayLike,
                       l1_upper_m: ArrayLike) -> tuple[Array, Array]:
        """Interval [a_lo, a_hi] (each (...,)) keeping extensions and l1 inside their ranges.

        l1_lower_m, l1_upper_m (m) broadcast against (..., 3): the slider travel, or a
        narrower box. Empty (a_lo > a_hi) when no tension level satisfies both.
        """
        lower = np.maximum(extension_range_m[0], np.asarray(l1_lower_m) - self.l1_offset_m)
        upper = np.minimum(extension_range_m[1], np.asarray(l1_upper_m) - self.l1_offset_m)
        with np.errstate(divide="ignore", invalid="ignore"):
            to_lower = (lower - self.base_extension_m) / self.direction
            to_upper = (upper - self.base_extension_m) / self.direction
        rising = self.direction > 0.0
        flat = self.direction == 0.0
        inside = (lower <= self.base_extension_m) & (self.base_extension_m <= upper)
        a_lo = np.where(flat, np.where(inside, -np.inf, np.inf),
                        np.where(rising, to_lower, to_upper))
        a_hi = np.where(flat, np.where(inside, np.inf, -np.inf),
                        np.where(rising, to_upper, to_lower))
        return a_lo.max(axis=-1), a_hi.min(axis=-1)


def _cross(a: Array, b: Array) -> Array:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def tension_line(p: CableRobotParams, l2: ArrayLike, x: ArrayLike,
                 external_force_n: ArrayLike = (0.0, 0.0)) -> TensionLine:
    """The equilibrium line at pose x (..., 2) in m for fixed base sliders l2 (..., 3) in m."""
    pull = pulling_map(p, l2, x)                                    # P (..., 2, 3)
    w = np.asarray(external_force_n, dtype=float)
    gram = pull @ np.swapaxes(pull, -1, -2)
    f_p = -(np.swapaxes(pull, -1, -2) @ np.linalg.solve(gram, w[..., None]))[..., 0]
    u1, u2, u3 = pull[..., 0], pull[..., 1], pull[..., 2]
    null = np.stack([_cross(u2, u3), _cross(u3, u1), _cross(u1, u2)], axis=-1)
    k = np.asarray(p.spring_rate_n_per_m)
    direction = null / k
    direction = direction / np.max(np.abs(direction), axis=-1, keepdims=True)
    return TensionLine(base_extension_m=f_p / k, direction=direction,
                       l1_offset_m=l1_for_extensions(p, l2, x, 0.0))
