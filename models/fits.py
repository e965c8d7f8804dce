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


def correlation_inflation(residuals: np.ndarray) -> float:
    """Factor (>= 1) by which serially correlated residuals inflate the variance of a
    least-squares estimate over what white residuals of the same scatter would give.

    The integrated autocorrelation 1 + 2 sum_k rho_k, summed over lags k in pairs until a pair
    sum drops below zero (Geyer's initial positive sequence): samples of a smooth, filtered
    or systematically misfitted series count as fewer independent ones.
    """
    r = np.asarray(residuals, dtype=np.float64)
    r = r - r.mean()
    n = r.size
    variance = float(r @ r)
    if n < 4 or variance == 0.0:
        return 1.0
    spectrum = np.fft.rfft(r, 2 * n)
    rho = np.fft.irfft(spectrum * np.conj(spectrum))[:n] / variance
    total = -1.0  # rho_0 = 1 enters the pairs once: -1 + 2 (rho_0 + rho_1 + ...)
    for k in range(0, n - 1, 2):
        pair = float(rho[k] + rho[k + 1])
        if pair < 0.0:
            break
        total += 2.0 * pair
    return max(1.0, total)


@dataclass(frozen=True)
class LinearFit:
    """y = design @ coefficients by least squares: coefficients, their covariance (scaled by
    the residual variance and its serial-correlation inflation), standard errors, the
    inflation factor, degrees of freedom and residual RMS (units of y and the design)."""

    coefficients: np.ndarray
    covariance: np.ndarray
    stderr: np.ndarray
    inflation: float
    dof: int
    residual_rms: float
    residuals: np.ndarray

    def interval95(self, index: int) -> tuple[float, float]:
        """The 95 % Student-t interval (low, high) of coefficient `index`."""
        half = student_t95(self.dof) * float(self.stderr[index])
        value = float(self.coefficients[index])
        return value - half, value + half


def fit_linear(design: np.ndarray, y: np.ndarray) -> LinearFit:
    """Least squares of y (n,) on the columns of `design` (n, p), with standard errors that
    count serially correlated residuals as fewer independent samples (correlation_inflation).
    Needs n > p."""
    design = np.asarray(design, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    n, p = design.shape
    if y.shape != (n,) or n <= p:
        raise ValueError(f"a linear fit needs more than {p} samples, got {y.shape}")
    coefficients, *_ = np.linalg.lstsq(design, y, rcond=None)
    residuals = y - design @ coefficients
    inflation = correlation_inflation(residuals)
    variance = float(residuals @ residuals) / (n - p)
    covariance = inflation * variance * np.linalg.pinv(design.T @ design)
    dof = max(1, round((n - p) / inflation))
    return LinearFit(coefficients, covariance, np.sqrt(np.clip(np.diag(covariance), 0.0, None)),
                     inflation, dof, float(np.sqrt(np.mean(residuals**2))), residuals)


CONFIDENCE = 0.95


def student_t95(dof: int) -> float:
    """The Student-t factor of a two-sided 95 % interval at `dof` (at least 1) degrees of
    freedom: the inverse Student-t distribution of scipy.special (imported here, not with the
    module: `bench show` stays fast; scipy.stats, which gives the same value, costs ~2 s)."""
    from scipy.special import stdtrit

    return float(stdtrit(max(dof, 1), 0.5 + CONFIDENCE / 2.0))


def normal95() -> float:
    """The normal factor of a two-sided 95 % interval (1.96; a type B term's coverage)."""
    from scipy.special import ndtri

    return float(ndtri(0.5 + CONFIDENCE / 2.0))


def interval95(estimate: float, stderr: float, dof: int) -> tuple[float, float]:
    """The 95 % Student-t interval estimate ± t(0.975, dof) * stderr (unit of the estimate)."""
    half = student_t95(dof) * stderr
    return estimate - half, estimate + half


def slope_interval95(fit: LineFit) -> tuple[float, float]:
    """The 95 % interval of a line fit's slope (n - 2 degrees of freedom)."""
    return interval95(fit.slope, fit.slope_stderr, fit.samples - 2)
