"""Link stiffness from torque-deflection data, model-free: local polynomial fits.

Around a load torque T the filtered balance (procedures.vsa.dynamics) reads
L(torque) = L(p(deflection)) + c_d L(rate), with p a low-degree polynomial of the deflection
and c_d the link damping, linear in the unknowns. As in the spring-model fit, p is evaluated on
the raw deflections inside the filter (the columns are the filtered powers L(x^k)), so the fit
stays unbiased where the deflection sweeps through a steep part of the curve within a filter
width. Fitted by least squares over the samples whose filtered torque lies within `window_nm`
of T (every sweep at one preset pooled, rising and falling branches together), the stiffness is
p' where p = T, with its 95 % interval (delta method, the root moving with the coefficients).
The damping term takes out the hysteresis of the moving link instead of assuming it away.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from models.fits import fit_linear, student_t95
from procedures.vsa.dynamics import FilteredSweep, GaussianFilter

MIN_SAMPLES = 20
"""Fewest samples a point of a stiffness curve uses; fewer gives NaN."""
MIN_ESTIMATE_SAMPLES = 200
"""Fewest samples the zero-load estimate uses (a cross-check of the fitted model: over fewer,
the few the sweeps spend in a narrow window, where the link accelerates through it, it is not
determined and gives NaN)."""


@dataclass(frozen=True)
class LocalStiffness:
    """Stiffness d(torque)/d(deflection) (N m/rad) at a load torque (N m) with its 95 %
    interval (low, high; from the fit's covariance, its residuals' serial correlation
    counted: models.fits.fit_linear), the fit's damping (N m s/rad), the samples used and the
    torque window (N m)."""

    torque_nm: float
    stiffness_nm_per_rad: float
    stiffness_ci95_nm_per_rad: tuple[float, float]
    damping_nm_s_per_rad: float
    samples: int
    window_nm: float
    degree: int


def _fit_at(sweeps: Sequence[FilteredSweep], filt: GaussianFilter, at_nm: float,
            window_nm: float, degree: int, min_samples: int) -> LocalStiffness:
    torque = np.concatenate([s.known_torque_nm for s in sweeps])
    near = np.abs(torque - at_nm) <= window_nm
    count = int(near.sum())
    unknown = (math.nan, math.nan)
    if count < max(min_samples, degree + 3):
        return LocalStiffness(at_nm, math.nan, unknown, math.nan, count, window_nm, degree)
    centre = float(np.median(np.concatenate([s.deflection_rad for s in sweeps])[near]))
    powers = np.concatenate([
        np.column_stack([filt.smooth((s.raw_deflection_rad - centre) ** k)
                         for k in range(degree + 1)] + [s.link_rate_rad_s]) for s in sweeps])
    fit = fit_linear(powers[near], torque[near])
    coefficients = fit.coefficients
    poly = np.polynomial.Polynomial(coefficients[:-1])
    roots = (poly - at_nm).roots()
    real = roots[np.abs(roots.imag) < 1e-9].real
    if not real.size:
        return LocalStiffness(at_nm, math.nan, unknown, float(coefficients[-1]), count,
                              window_nm, degree)
    root = float(real[np.argmin(np.abs(real))])
    slope, curvature = float(poly.deriv()(root)), float(poly.deriv(2)(root))
    # d slope / d c_k at the root, which moves with the coefficients (p(root) = at_nm)
    values = np.array([root**k for k in range(degree + 1)])
    gradient = np.array([k * root ** (k - 1) if k else 0.0 for k in range(degree + 1)]) \
        - curvature * values / slope
    variance = float(gradient @ fit.covariance[:-1, :-1] @ gradient)
    half = student_t95(fit.dof) * math.sqrt(max(variance, 0.0))
    return LocalStiffness(at_nm, slope, (slope - half, slope + half), float(coefficients[-1]),
                          count, window_nm, degree)


def local_stiffness(sweeps: Sequence[FilteredSweep], filt: GaussianFilter, at_torque_nm: float,
                    window_nm: float, degree: int = 3) -> LocalStiffness:
    """Stiffness (N m/rad) at the load torque `at_torque_nm` (N m) from the sweeps of one
    preset (filtered by `filt`), fitting the samples within `window_nm` (N m) with a
    polynomial of `degree`; NaN over fewer than MIN_ESTIMATE_SAMPLES."""
    return _fit_at(sweeps, filt, at_torque_nm, window_nm, degree, MIN_ESTIMATE_SAMPLES)


def stiffness_curve(sweeps: Sequence[FilteredSweep], filt: GaussianFilter,
                    torques_nm: np.ndarray, window_nm: float, degree: int = 2) -> np.ndarray:
    """Stiffness (N m/rad) at each load torque of `torques_nm` (N m), NaN where the sweeps
    have too few samples (see `local_stiffness`)."""
    return np.array([_fit_at(sweeps, filt, float(t), window_nm, degree, MIN_SAMPLES)
                     .stiffness_nm_per_rad for t in torques_nm])
