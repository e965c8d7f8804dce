"""Least-squares fits that return their uncertainty, for procedures' analysis steps."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LineFit:
    """y = slope * x + intercept, with 1-sigma standard errors and the residual RMS.

    Units are those of the data: slope in y-unit per x-unit, intercept and residual in y-unit.
    """

    slope: float
    slope_stderr: float
    intercept: float
    intercept_stderr: float
    residual_rms: float
    samples: int


def fit_line(x: np.ndarray, y: np.ndarray) -> LineFit:
    """Ordinary least squares of a straight line through (x, y); needs at least 3 points."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if x.shape != y.shape or x.size < 3:
        raise ValueError(f"a line fit needs >= 3 matching points, got {x.shape} and {y.shape}")
    design = np.column_stack([x, np.ones_like(x)])
    coefficients, *_ = np.linalg.lstsq(design, y, rcond=None)
    residuals = y - design @ coefficients
    variance = float(residuals @ residuals) / (x.size - 2)
    covariance = variance * np.linalg.inv(design.T @ design)
    return LineFit(float(coefficients[0]), float(np.sqrt(covariance[0, 0])),
                   float(coefficients[1]), float(np.sqrt(covariance[1, 1])),
                   float(np.sqrt(np.mean(residuals ** 2))), int(x.size))


CONFIDENCE = 0.95


def interval95(estimate: float, stderr: float, dof: int) -> tuple[float, float]:
    """The 95 % Student-t interval estimate ± t(0.975, dof) * stderr (unit of the estimate)."""
    from scipy import stats

    half = float(stats.t.ppf(0.5 + CONFIDENCE / 2.0, max(dof, 1))) * stderr
    return estimate - half, estimate + half


def slope_interval95(fit: LineFit) -> tuple[float, float]:
    """The 95 % interval of a line fit's slope (n - 2 degrees of freedom)."""
    return interval95(fit.slope, fit.slope_stderr, fit.samples - 2)
