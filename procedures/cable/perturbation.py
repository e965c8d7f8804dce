"""Cartesian stiffness from end-effector displacements under known forces, with its uncertainty.

With the sliders held, the end-effector settles at x_j = x0 + C f_j under each applied force
f_j (N). The least-squares fit of x0 (m) and the compliance C (m/N) over every force (at least
two independent directions, best both signs of each) gives K = C^-1, symmetrised. Friction
makes the end-effector stop anywhere within static force / K of each equilibrium, and the
random disturbance moves it; both show as the fit's residual scatter, which gives the
covariance of C (the residual variance, pooled over x and y, times (F^T F)^-1). Intervals of
anything computed from K (eigenvalues, isotropy, the major axis and its alignment, the maximum
stiffness) are the 2.5 and 97.5 percentiles over draws of C from that covariance.

Which forces: `force_magnitudes` gives the largest force along each candidate direction that
keeps the predicted displacement within the allowed one and every spring inside its extension
range (a spring kept just above slack by the plan allows no force that would shorten it);
`choose_directions` keeps the usable ones (above the casters' stiction) spread as widely as
possible. K is identified when two of them are independent; otherwise `limiting_spring` names
the spring whose range forbids the rest.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]
DRAWS = 4000
"""Draws of C for the percentile intervals."""
MIN_SEPARATION_RAD = math.radians(30.0)
"""Two force directions count as independent when at least this far from parallel."""


@dataclass(frozen=True)
class StiffnessFit:
    """Measured stiffness K (2, 2) (N/m), its eigenvalues (N/m), the unloaded pose (m), the
    residual RMS of the fitted positions (m), the covariance (4, 4) of the compliance's
    entries (m/N, row-major), poses and degrees of freedom."""

    stiffness_n_per_m: Array
    eigenvalues_n_per_m: Array
    unloaded_pose_m: Array
    residual_rms_m: float
    samples: int
    compliance_m_per_n: Array
    compliance_covariance: Array
    dof: int

    def stiffness_draws(self, draws: int = DRAWS, seed: int = 0) -> Array:
        """K (draws, 2, 2) (N/m) from compliances drawn from the fit's covariance."""
        rng = np.random.default_rng(seed)
        c = rng.multivariate_normal(self.compliance_m_per_n.ravel(),
                                    self.compliance_covariance, size=draws,
                                    check_valid="ignore").reshape(draws, 2, 2)
        with np.errstate(all="ignore"):
            k = np.linalg.inv(c)
        return np.asarray(0.5 * (k + np.swapaxes(k, -1, -2)), dtype=np.float64)

    def interval95(self, quantity: Callable[[Array], Array]) -> tuple[float, float, float]:
        """quantity(K) (K as (..., 2, 2) N/m) at the fit and its 95 % interval (low, high),
        the percentiles over the draws."""
        with np.errstate(all="ignore"):
            values = np.asarray(quantity(self.stiffness_draws()), dtype=float)
        values = values[np.isfinite(values)]
        value = float(np.asarray(quantity(self.stiffness_n_per_m[None]))[0])
        if values.size < 0.9 * DRAWS:
            return value, math.nan, math.nan
        low, high = np.percentile(values, [2.5, 97.5])
        return value, float(low), float(high)


def fit_stiffness(forces_n: ArrayLike, poses_m: ArrayLike) -> StiffnessFit:
    """Fit x = x0 + C f to forces (m, 2) (N) and settled poses (m, 2) (m)."""
    f = np.asarray(forces_n, dtype=float)
    x = np.asarray(poses_m, dtype=float)
    if f.shape != x.shape or f.shape[0] < 4 or np.linalg.matrix_rank(f - f.mean(axis=0)) < 2:
        raise ValueError("a stiffness fit needs >= 4 poses under forces in two directions")
    design = np.column_stack([f, np.ones(len(f))])
    coefficients, *_ = np.linalg.lstsq(design, x, rcond=None)
    compliance = coefficients[:2].T
    k = np.linalg.inv(compliance)
    k = 0.5 * (k + k.T)
    residual = x - design @ coefficients
    dof = 2 * (len(f) - 3)
    variance = float(np.sum(residual**2)) / dof
    block = variance * np.linalg.inv(design.T @ design)[:2, :2]
    covariance = np.zeros((4, 4))
    covariance[:2, :2] = block  # row x of C: dx / (fx, fy)
    covariance[2:, 2:] = block  # row y
    eigenvalues = np.asarray(np.linalg.eigvalsh(k), dtype=np.float64)
    return StiffnessFit(k, eigenvalues, coefficients[2],
                        float(np.sqrt(np.mean(np.sum(residual**2, axis=1)))), len(f),
                        compliance, covariance, dof)


def major_axis_deg(k: ArrayLike) -> Array:
    """Angle (deg, in [0, 180)) of the major axis of K (..., 2, 2)."""
    _, vectors = np.linalg.eigh(np.asarray(k, dtype=float))
    major = vectors[..., :, 1]
    return np.mod(np.degrees(np.arctan2(major[..., 1], major[..., 0])), 180.0)


def axis_spread_deg(k_draws: Array) -> float:
    """Half the 95 % range (deg) of the major axis over draws of K, as an axial angle (the
    angle doubled is averaged on the circle, so 0 and 180 deg are one axis)."""
    doubled = np.radians(2.0 * major_axis_deg(k_draws))
    mean = math.atan2(float(np.mean(np.sin(doubled))), float(np.mean(np.cos(doubled))))
    spread = np.degrees(np.angle(np.exp(1j * (doubled - mean)))) / 2.0
    low, high = np.percentile(spread, [2.5, 97.5])
    return float(0.5 * (high - low))


def candidate_directions(count: int) -> Array:
    """Unit force directions (count, 2), evenly over the full circle."""
    angles = 2.0 * np.pi * np.arange(count) / count
    return np.column_stack([np.cos(angles), np.sin(angles)])


def force_magnitudes(units: ArrayLike, stiffness_n_per_m: ArrayLike, pulling: ArrayLike,
                     extensions_m: ArrayLike, extension_range_m: tuple[float, float],
                     max_displacement_m: float, overshoot: float = 2.0) -> Array:
    """The largest force (N) along each unit direction (m, 2) that keeps the predicted
    displacement within max_displacement_m (m) and every spring extension (3,) (m) inside
    extension_range_m (m), the dynamic overshoot of a force step taken as `overshoot` times
    the static displacement. K (2, 2) in N/m and the pulling map P (2, 3) are the model's.

    A displacement dx changes extension i by -u_i . dx (towards pulley i shortens it).
    """
    room = _rooms(units, stiffness_n_per_m, pulling, extensions_m, extension_range_m,
                  overshoot)
    displacement = np.asarray(units, dtype=float) @ np.linalg.inv(
        np.asarray(stiffness_n_per_m, dtype=float)).T
    limit = max_displacement_m / np.linalg.norm(displacement, axis=1)
    return np.maximum(np.minimum(room.min(axis=1), limit), 0.0)


RELEASE_SWING = 0.5
"""How far the end-effector swings back through its rest when a force comes off, as a
fraction of the static displacement (lightly damped, less the casters' Coulomb friction)."""


def _rooms(units: ArrayLike, stiffness_n_per_m: ArrayLike, pulling: ArrayLike,
           extensions_m: ArrayLike, extension_range_m: tuple[float, float],
           overshoot: float) -> Array:
    """The force (N) along each direction (m, 2) that takes each spring (3) to the end of
    its range (m, 3), the step's swing counted both ways: applied, the end-effector swings
    `overshoot` times the static displacement out; taken off, back through its rest by
    RELEASE_SWING times it. Infinite where the force moves no spring."""
    compliance = np.linalg.inv(np.asarray(stiffness_n_per_m, dtype=float))
    displacement = np.asarray(units, dtype=float) @ compliance.T      # (m, 2) per N
    static = -displacement @ np.asarray(pulling, dtype=float)          # (m, 3) per N
    e = np.asarray(extensions_m, dtype=float)
    low, high = extension_range_m
    rooms = []
    for change in (overshoot * static, -RELEASE_SWING * static):
        with np.errstate(divide="ignore", invalid="ignore"):
            rooms.append(np.where(change > 0.0, (high - e) / change,
                                  np.where(change < 0.0, (low - e) / change, np.inf)))
    return np.minimum(*rooms)


def choose_directions(units: Array, magnitudes: Array, minimum_n: float,
                      count: int) -> NDArray[np.intp]:
    """Indices of up to `count` usable directions (force >= minimum_n), chosen one by one to
    lie as far as possible from those already chosen (the strongest first)."""
    usable = [int(i) for i in np.flatnonzero(magnitudes >= minimum_n)]
    if not usable:
        return np.zeros(0, dtype=np.intp)
    chosen = [max(usable, key=lambda i: magnitudes[i])]
    while len(chosen) < min(count, len(usable)):
        rest = [i for i in usable if i not in chosen]
        chosen.append(max(rest, key=lambda i: min(
            float(np.arccos(np.clip(units[i] @ units[j], -1.0, 1.0))) for j in chosen)))
    return np.array(sorted(chosen), dtype=np.intp)


def identifies(units: Array) -> bool:
    """True when two of the directions (m, 2) are independent (MIN_SEPARATION_RAD)."""
    for a in range(len(units)):
        for b in range(a + 1, len(units)):
            if abs(float(units[a, 0] * units[b, 1] - units[a, 1] * units[b, 0])) >= \
                    math.sin(MIN_SEPARATION_RAD):
                return True
    return False


def limiting_spring(units: Array, stiffness_n_per_m: ArrayLike, pulling: ArrayLike,
                    extensions_m: ArrayLike, extension_range_m: tuple[float, float],
                    minimum_n: float, overshoot: float = 2.0) -> tuple[int, float]:
    """The spring (1-3) that most often holds a direction's force below `minimum_n` (N), and
    its extension (m)."""
    room = _rooms(units, stiffness_n_per_m, pulling, extensions_m, extension_range_m,
                  overshoot)
    blocked = np.argmin(room, axis=1)[room.min(axis=1) < minimum_n]
    spring = int(np.bincount(blocked, minlength=3).argmax()) if blocked.size else 0
    return spring + 1, float(np.asarray(extensions_m, dtype=float)[spring])
