"""End-effector paths for trajectory planning."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from models.arrays import Array


def circle_path(n_points: int = 360, radius_m: float = 0.060,
                centre_m: ArrayLike = (0.0, 0.0)) -> Array:
    """n_points poses (n, 2) in m on a circle, counter-clockwise from its leftmost point.

    The paper's tracking task (Sec. IV): radius 60 mm about (0, 0) from (-60, 0) mm. The
    points are evenly spaced in angle and the start is not repeated at the end.
    """
    angles = np.pi + 2.0 * np.pi * np.arange(n_points) / n_points
    offsets = radius_m * np.stack([np.cos(angles), np.sin(angles)], axis=-1)
    return np.asarray(centre_m, dtype=float) + offsets
