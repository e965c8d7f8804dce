"""Planning limits (paper eq. 7 constraints) and how far a configuration sits inside them."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from models.arrays import Array, BoolArray
from models.cable_robot import CableRobotParams, cable_force, spring_extensions


@dataclass(frozen=True)
class PlanningLimits:
    """Margins the planner keeps inside the hard limits of CableRobotParams.

    Springs are kept in [extension_margin_m, max - extension_margin_m], the open interval
    (0, max) of eq. 7 made closed, so that no cable plans to go slack. equilibrium_tol_n is
    the net force (N) below which a configuration counts as holding its pose.
    """

    extension_margin_m: float = 0.002
    equilibrium_tol_n: float = 1e-6

    def extension_range_m(self, p: CableRobotParams) -> tuple[float, float]:
        """Planned spring extension interval (m)."""
        return self.extension_margin_m, p.max_spring_extension_m - self.extension_margin_m


DEFAULT_LIMITS = PlanningLimits()


@dataclass(frozen=True)
class ConstraintMargins:
    """Distances inside the hard limits (negative: violated), each (...,)."""

    travel_m: Array               # smallest distance of any slider to its travel ends
    extension_low_m: Array        # smallest spring extension (> 0: every cable taut)
    extension_high_m: Array       # max extension minus the largest spring extension
    equilibrium_residual_n: Array  # |P f + w| at the pose

    def satisfied(self, equilibrium_tol_n: float) -> BoolArray:
        """True where travel, extension (0, max) and equilibrium all hold."""
        return ((self.travel_m >= 0.0) & (self.extension_low_m > 0.0)
                & (self.extension_high_m >= 0.0)
                & (self.equilibrium_residual_n <= equilibrium_tol_n))


def constraint_margins(p: CableRobotParams, l1: ArrayLike, l2: ArrayLike, x: ArrayLike,
                       external_force_n: ArrayLike = (0.0, 0.0)) -> ConstraintMargins:
    """Margins of slider configurations l1, l2 (..., 3) in m holding pose x (..., 2) in m."""
    lo, hi = p.slider_travel_m
    sliders = np.concatenate(np.broadcast_arrays(np.asarray(l1, float), np.asarray(l2, float)),
                             axis=-1)
    e = spring_extensions(p, l1, l2, x)
    net = cable_force(p, l1, l2, x) + np.asarray(external_force_n, dtype=float)
    return ConstraintMargins(
        travel_m=np.minimum(sliders - lo, hi - sliders).min(axis=-1),
        extension_low_m=e.min(axis=-1),
        extension_high_m=p.max_spring_extension_m - e.max(axis=-1),
        equilibrium_residual_n=np.linalg.norm(net, axis=-1),
    )


def point_margins(p: CableRobotParams, sliders_m: Sequence[float], extensions_m: Sequence[float],
                  net_force_n: tuple[float, float]) -> ConstraintMargins:
    """constraint_margins of one configuration from what its evaluation already gives: its six
    sliders (m), spring extensions (m) and net force P f + w (N), in plain floats."""
    lo, hi = p.slider_travel_m
    travel, low, high, residual = np.array([
        min(min(s - lo, hi - s) for s in sliders_m), min(extensions_m),
        p.max_spring_extension_m - max(extensions_m), math.hypot(*net_force_n)])
    return ConstraintMargins(travel_m=travel, extension_low_m=low, extension_high_m=high,
                             equilibrium_residual_n=residual)
