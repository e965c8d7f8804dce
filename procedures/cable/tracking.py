"""Tracking errors of a followed path: tracked minus commanded end-effector positions.

The error of a tracker frame is its position minus the commanded pose at its capture time.
As the paper discusses (Sec. IV-C), much of it is a constant offset from uncertain geometry
and springs; the figures after removing the mean error show how well the path's shape is
followed. The tracker's own noise is no error of the end-effector: it is estimated from the
frames themselves (`tracker_noise_m`) and taken out of the RMS figures in quadrature (its
variance, per axis, twice from the mean square of the 2-D error); the largest errors are the
frames' as seen, noise included.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

EVEN_SPACING = 0.1
"""Frame triples whose two gaps differ by more than this fraction of the frame period (a
dropout between them) are left out of the noise estimate."""


@dataclass(frozen=True)
class TrackingErrors:
    """RMS and largest error magnitude (mm), the same after removing the mean error, the
    mean error (offset) itself (mm), the tracker's noise taken out of the RMS figures (mm, per
    axis) and the number of frames."""

    rms_mm: float
    max_mm: float
    rms_offset_removed_mm: float
    max_offset_removed_mm: float
    offset_mm: tuple[float, float]
    tracker_noise_mm: float
    frames: int


def tracker_noise_m(frame_times_s: ArrayLike, tracked_m: ArrayLike) -> float:
    """The standard deviation (m, per axis) of the tracker's frame-to-frame noise, from the
    second differences of evenly spaced frames (s, (n,); m, (n, 2)): a path smooth at the
    frame rate (mm/s against 120 frames a second) leaves them the noise alone, whose mean
    square there is 6 sigma^2. 0 with fewer than three frames."""
    times = np.asarray(frame_times_s, dtype=float)
    positions = np.asarray(tracked_m, dtype=float)
    if len(times) < 3:
        return 0.0
    gaps = np.diff(times)
    even = np.abs(gaps[1:] - gaps[:-1]) <= EVEN_SPACING * float(np.median(gaps))
    if not even.any():
        return 0.0
    second = positions[2:] - 2.0 * positions[1:-1] + positions[:-2]
    return math.sqrt(float(np.mean(second[even] ** 2)) / 6.0)


def _rms_without_noise(squared_mm2: np.ndarray, noise_mm: float) -> float:
    """RMS (mm) of 2-D errors whose squared magnitudes are `squared_mm2`, less the noise's
    variance on both axes (never below 0)."""
    return math.sqrt(max(float(np.mean(squared_mm2)) - 2.0 * noise_mm**2, 0.0))


def tracking_errors(frame_times_s: ArrayLike, tracked_m: ArrayLike, commanded_m: ArrayLike
                    ) -> TrackingErrors:
    """Errors of tracked (n, 2) against commanded (n, 2) positions (m) of frames captured at
    `frame_times_s` (n,) (s)."""
    error = (np.asarray(tracked_m, dtype=float) - np.asarray(commanded_m, dtype=float)) * 1e3
    if len(error) == 0:
        raise ValueError("no tracker frames to compare with the commanded path")
    noise_mm = tracker_noise_m(frame_times_s, tracked_m) * 1e3
    offset = error.mean(axis=0)
    squared = np.sum(error**2, axis=1)
    centred = np.sum((error - offset) ** 2, axis=1)
    return TrackingErrors(_rms_without_noise(squared, noise_mm), float(np.sqrt(squared.max())),
                          _rms_without_noise(centred, noise_mm), float(np.sqrt(centred.max())),
                          (float(offset[0]), float(offset[1])), noise_mm, len(error))
