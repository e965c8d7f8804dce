"""Spring rate and rest length of one cable from force against cable length.

The spring's law f = k (rho - l0) is a line in the cable length rho (mm): the fit of force
(N) against rho - mean(rho) gives k as its slope and the force at the mean length as its
intercept, uncorrelated, so l0 = mean(rho) - intercept / k has the delta-method standard
error sqrt(se_b^2 / k^2 + (b / k^2)^2 se_k^2). Intervals are 95 % Student t with n - 2
degrees of freedom. A constant error of every computed length (the frame's vertices off their
drawn positions, the clamp pose as the tracker saw it) shifts l0 and leaves k alone, and no
scatter shows it: its standard uncertainty (`length_uncertainty_mm`, type B) is added to the
rest length's interval in quadrature, at the normal 95 % factor. Hysteresis is the largest
force difference between the up and down passes at the same set-point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from models.fits import fit_line, normal95, student_t95


@dataclass(frozen=True)
class CableSpringFit:
    """One cable's calibration: rate (N/mm), rest length (mm), their 95 % intervals and
    standard errors (the rest length's besides the length uncertainty it carries),
    hysteresis (N), R^2 and the fit's residual RMS (N)."""

    cable: int
    spring_rate_n_per_mm: float
    spring_rate_stderr_n_per_mm: float
    spring_rate_ci95_n_per_mm: tuple[float, float]
    rest_length_mm: float
    rest_length_stderr_mm: float
    rest_length_length_uncertainty_mm: float
    """Standard uncertainty (type B) of a constant error of the computed lengths (mm)."""
    rest_length_ci95_mm: tuple[float, float]
    hysteresis_n: float
    r_squared: float
    residual_rms_n: float
    samples: int


def fit_spring(cable: int, length_mm: ArrayLike, force_n: ArrayLike,
               up_force_n: ArrayLike, down_force_n: ArrayLike,
               length_uncertainty_mm: float = 0.0) -> CableSpringFit:
    """Fit cable `cable` (1-3) from lengths rho (mm) and forces (N) of every step; up and
    down forces (N) are the passes' readings at the shared set-points, in the same order;
    `length_uncertainty_mm` the standard uncertainty of a constant length error (mm)."""
    rho = np.asarray(length_mm, dtype=float)
    force = np.asarray(force_n, dtype=float)
    centre = float(rho.mean())
    line = fit_line(rho - centre, force)
    k, b = line.slope, line.intercept
    rest = centre - b / k
    rest_se = math.sqrt(line.intercept_stderr**2 / k**2 + (b / k**2)**2 * line.slope_stderr**2)
    t = student_t95(line.samples - 2)
    total = float(np.sum((force - force.mean())**2))
    r_squared = 1.0 - line.samples * line.residual_rms**2 / total if total > 0 else math.nan
    hysteresis = float(np.max(np.abs(np.asarray(up_force_n) - np.asarray(down_force_n))))
    rest_half = math.hypot(t * rest_se, normal95() * length_uncertainty_mm)
    return CableSpringFit(cable, k, line.slope_stderr, (k - t * line.slope_stderr,
                                                   k + t * line.slope_stderr),
                     rest, rest_se, length_uncertainty_mm, (rest - rest_half, rest + rest_half),
                     hysteresis, r_squared, line.residual_rms, line.samples)
