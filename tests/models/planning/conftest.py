"""Independent check of planned configurations, shared by the planning tests.

It recomputes the frame, the cable lengths, the tensions and the net force from the paper's
description with its own arithmetic (Cartesian vertices, no call into the model or the
optimiser), so a planner bug cannot hide behind the function it used as a constraint.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

SIDE_DISTANCE_M = 0.254
SPRING_RATE_N_PER_M = np.array([46.0, 55.0, 88.0])
REST_LENGTH_M = np.array([0.700, 0.700, 0.690])
TRAVEL_M = (0.040, 0.320)
MAX_EXTENSION_M = 0.100
EQUILIBRIUM_TOL_N = 1e-6
SLIDER_TOL_M = 1e-12            # rounding allowance at the travel ends


def _vertices() -> np.ndarray:
    half_side = np.sqrt(3.0) * SIDE_DISTANCE_M
    return np.array([[-half_side, -SIDE_DISTANCE_M], [half_side, -SIDE_DISTANCE_M],
                     [0.0, 2.0 * SIDE_DISTANCE_M]])


def check_configuration(l1: np.ndarray, l2: np.ndarray, pose: np.ndarray) -> None:
    """Assert travel, spring extension in (0, max) and P f = 0 for (..., 3) sliders at pose."""
    l1, l2, pose = (np.asarray(a, dtype=float) for a in (l1, l2, pose))
    for name, s in (("l1", l1), ("l2", l2)):
        assert np.all(s >= TRAVEL_M[0] - SLIDER_TOL_M), f"{name} below travel: {s.min()}"
        assert np.all(s <= TRAVEL_M[1] + SLIDER_TOL_M), f"{name} above travel: {s.max()}"
    v = _vertices()
    rails = np.roll(v, -1, axis=0) - v
    rails /= np.linalg.norm(rails, axis=1)[:, None]
    to_pulley = v + l2[..., None] * rails - pose[..., None, :]
    d = np.linalg.norm(to_pulley, axis=-1)
    extension = l1 + l2 + d - REST_LENGTH_M
    assert np.all(extension > 0.0), f"slack cable: {extension.min()}"
    assert np.all(extension < MAX_EXTENSION_M), f"spring over-extended: {extension.max()}"
    force = ((SPRING_RATE_N_PER_M * extension / d)[..., None] * to_pulley).sum(axis=-2)
    residual = np.linalg.norm(force, axis=-1)
    assert np.all(residual < EQUILIBRIUM_TOL_N), f"pose not held: {residual.max()} N"


@pytest.fixture
def independent_check() -> Callable[[np.ndarray, np.ndarray, np.ndarray], None]:
    """The independent configuration check."""
    return check_configuration
