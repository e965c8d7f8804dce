"""Cartesian stiffness from end-effector displacements under known forces.

With the sliders held, the end-effector settles at x_j = x0 + C f_j under each applied force
f_j (N). The least-squares fit of x0 (m) and the compliance C (m/N) over every force (at least
two independent directions, best both signs of each) gives K = C^-1, symmetrised. Friction
makes the end-effector stop anywhere within static force / K of each equilibrium, which is
why both signs of every force are applied and the residual is reported.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]


@dataclass(frozen=True)
class StiffnessFit:
    """Measured stiffness K (2, 2) (N/m), its eigenvalues (N/m), the unloaded pose (m) and
    the residual RMS of the fitted positions (m)."""

    stiffness_n_per_m: Array
    eigenvalues_n_per_m: Array
    unloaded_pose_m: Array
    residual_rms_m: float
    samples: int


def fit_stiffness(forces_n: ArrayLike, poses_m: ArrayLike) -> StiffnessFit:
    """Fit x = x0 + C f to forces (m, 2) (N) and settled poses (m, 2) (m)."""
    f = np.asarray(forces_n, dtype=float)
    x = np.asarray(poses_m, dtype=float)
    if f.shape != x.shape or f.shape[0] < 3 or np.linalg.matrix_rank(f - f.mean(axis=0)) < 2:
        raise ValueError("a stiffness fit needs >= 3 poses under forces in two directions")
    design = np.column_stack([f, np.ones(len(f))])
    coefficients, *_ = np.linalg.lstsq(design, x, rcond=None)
    compliance = coefficients[:2].T
    k = np.linalg.inv(compliance)
    k = 0.5 * (k + k.T)
    residual = x - design @ coefficients
    eigenvalues = np.asarray(np.linalg.eigvalsh(k), dtype=np.float64)
    return StiffnessFit(k, eigenvalues, coefficients[2],
                        float(np.sqrt(np.mean(np.sum(residual**2, axis=1)))), len(f))


def perturbation_directions(directions: int) -> Array:
    """Unit force directions (2 directions, 2): each of `directions` angles over 180 deg,
    then its opposite."""
    angles = np.pi * np.arange(directions) / directions
    units = np.column_stack([np.cos(angles), np.sin(angles)])
    signs = np.tile([1.0, -1.0], directions)[:, None]
    return signs * np.repeat(units, 2, axis=0)


def force_magnitudes(units: ArrayLike, stiffness_n_per_m: ArrayLike, pulling: ArrayLike,
                     extensions_m: ArrayLike, extension_range_m: tuple[float, float],
                     max_displacement_m: float, overshoot: float = 2.0) -> Array:
    """The largest force (N) along each unit direction (m, 2) that keeps the predicted
    displacement within max_displacement_m (m) and every spring extension (3,) (m) inside
    extension_range_m (m), the dynamic overshoot of a force step taken as `overshoot` times
    the static displacement. K (2, 2) in N/m and the pulling map P (2, 3) are the model's.

    A displacement dx changes extension i by -u_i . dx (towards pulley i shortens it).
    """
    u = np.asarray(units, dtype=float)
    compliance = np.linalg.inv(np.asarray(stiffness_n_per_m, dtype=float))
    displacement = u @ compliance.T                       # (m, 2) per N
    change = -displacement @ np.asarray(pulling, dtype=float) * overshoot  # (m, 3) per N
    e = np.asarray(extensions_m, dtype=float)
    low, high = extension_range_m
    with np.errstate(divide="ignore"):
        room = np.where(change > 0.0, (high - e) / change,
                        np.where(change < 0.0, (low - e) / change, np.inf))
    limit = max_displacement_m / np.linalg.norm(displacement, axis=1)
    return np.maximum(np.minimum(room.min(axis=1), limit), 0.0)
