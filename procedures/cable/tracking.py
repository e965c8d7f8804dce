"""Tracking errors of a followed path: tracked minus commanded end-effector positions.

The error of a tracker frame is its position minus the commanded pose at its capture time.
As the paper discusses (Sec. IV-C), much of it is a constant offset from uncertain geometry
and springs; the figures after removing the mean error show how well the path's shape is
followed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike


@dataclass(frozen=True)
class TrackingErrors:
    """RMS and largest error magnitude (mm), the same after removing the mean error, the
    mean error (offset) itself (mm) and the number of frames."""

    rms_mm: float
    max_mm: float
    rms_offset_removed_mm: float
    max_offset_removed_mm: float
    offset_mm: tuple[float, float]
    frames: int


def tracking_errors(tracked_m: ArrayLike, commanded_m: ArrayLike) -> TrackingErrors:
    """Errors of tracked (n, 2) against commanded (n, 2) positions (m)."""
    error = (np.asarray(tracked_m, dtype=float) - np.asarray(commanded_m, dtype=float)) * 1e3
    if len(error) == 0:
        raise ValueError("no tracker frames to compare with the commanded path")
    offset = error.mean(axis=0)
    magnitude = np.linalg.norm(error, axis=1)
    centred = np.linalg.norm(error - offset, axis=1)
    return TrackingErrors(float(np.sqrt(np.mean(magnitude**2))), float(magnitude.max()),
                          float(np.sqrt(np.mean(centred**2))), float(centred.max()),
                          (float(offset[0]), float(offset[1])), len(error))
