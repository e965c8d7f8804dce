"""The sample a motion-capture tracker (OptiTrack-like) delivers: the planar pose of a marker.

A tracker is not a CAN node; its sample is the one record both sides share: the simulated
source (sim) produces it, the driver interface (drivers/tracker.py) hands it on.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class TrackerSample:
    """One tracker frame: capture time (s), marker position (m) in the bench frame, validity."""

    time_s: float
    x_m: float
    y_m: float
    valid: bool
