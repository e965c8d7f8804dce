"""Link stiffness from torque-deflection data, model-free: local polynomial fits.

Around a load torque T the filtered balance (procedures.vsa.dynamics) reads
torque = p(deflection) + c_d rate, with p a low-degree polynomial of the deflection and c_d
the link damping, linear in the unknowns. Fitted by least squares over the samples whose
torque lies within `window_nm` of T (every sweep at one preset pooled, rising and falling
branches together), the stiffness is p' where p = T. The damping term takes out the
hysteresis of the moving link instead of assuming it away.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from procedures.vsa.dynamics import FilteredSweep

MIN_SAMPLES = 20
"""Fewest samples a local fit uses; fewer gives NaN."""


@dataclass(frozen=True)
class LocalStiffness:
    """Stiffness d(torque)/d(deflection) (N m/rad) at a load torque (N m), with the fit's
    damping (N m s/rad), the samples used and the torque window (N m)."""

    torque_nm: float
    stiffness_nm_per_rad: float
    damping_nm_s_per_rad: float
    samples: int
    window_nm: float
    degree: int


def _pooled(sweeps: Sequence[FilteredSweep]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return (np.concatenate([s.known_torque_nm for s in sweeps]),
            np.concatenate([s.deflection_rad for s in sweeps]),
            np.concatenate([s.link_rate_rad_s for s in sweeps]))


def _fit_at(torque: np.ndarray, deflection: np.ndarray, rate: np.ndarray, at_nm: float,
            window_nm: float, degree: int) -> LocalStiffness:
    near = np.abs(torque - at_nm) <= window_nm
    count = int(near.sum())
    if count < max(MIN_SAMPLES, degree + 3):
        return LocalStiffness(at_nm, math.nan, math.nan, count, window_nm, degree)
    centre = float(np.median(deflection[near]))
    x = deflection[near] - centre
    design = np.column_stack([x**k for k in range(degree + 1)] + [rate[near]])
    coefficients, *_ = np.linalg.lstsq(design, torque[near], rcond=None)
    poly = np.polynomial.Polynomial(coefficients[:-1])
    roots = (poly - at_nm).roots()
    real = roots[np.abs(roots.imag) < 1e-9].real
    if not real.size:
        return LocalStiffness(at_nm, math.nan, float(coefficients[-1]), count, window_nm, degree)
    root = real[np.argmin(np.abs(real))]
    return LocalStiffness(at_nm, float(poly.deriv()(root)), float(coefficients[-1]), count,
                          window_nm, degree)


def local_stiffness(sweeps: Sequence[FilteredSweep], at_torque_nm: float, window_nm: float,
                    degree: int = 3) -> LocalStiffness:
    """Stiffness (N m/rad) at the load torque `at_torque_nm` (N m) from the sweeps of one
    preset, fitting the samples within `window_nm` (N m) with a polynomial of `degree`."""
    return _fit_at(*_pooled(sweeps), at_torque_nm, window_nm, degree)


def stiffness_curve(sweeps: Sequence[FilteredSweep], torques_nm: np.ndarray,
                    window_nm: float, degree: int = 2) -> np.ndarray:
    """Stiffness (N m/rad) at each load torque of `torques_nm` (N m), NaN where the sweeps
    have too few samples (see `local_stiffness`)."""
    pooled = _pooled(sweeps)
    return np.array([_fit_at(*pooled, float(t), window_nm, degree).stiffness_nm_per_rad
                     for t in torques_nm])
