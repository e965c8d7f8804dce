"""What the cable bench watches every cycle, from the drivers' measurements only.

Spring extensions from the measured slider positions and the end-effector pose (the clamp pose
while clamped, else the tracker's last valid frame), through the planner's model: a cable at
or below `slack_extension_m` is slack, one within `over_extension_margin_m` (the model's
uncertainty of an extension: the described rest-length tolerance, or the calibration's
interval) of the maximum is over-extended, so the monitor names it before the spring is. The
tracker's frames go through `drivers.tracker.DropoutDetector`. Each ends the run with a
ProcedureAbortError naming what was seen.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from drivers.tracker import DropoutDetector, TrackerSample
from models.cable_robot import CableRobotParams, spring_extensions
from procedures.base import ProcedureAbortError

Array = NDArray[np.float64]


class CableMonitor:
    """Slack, over-extension and tracker-dropout checks (thresholds in m and s)."""

    def __init__(self, params: CableRobotParams, tracker_max_gap_s: float,
                 slack_extension_m: float = 0.0, over_extension_margin_m: float = 0.0) -> None:
        self.params = params
        self.slack_extension_m = slack_extension_m
        self.over_extension_m = params.max_spring_extension_m - over_extension_margin_m
        """Model extension (m) from which a cable counts as over-extended."""
        self.dropouts = DropoutDetector(tracker_max_gap_s)

    def tracker_frame(self, sample: TrackerSample) -> None:
        """Account for the tracker's newest frame; abort in a dropout."""
        if self.dropouts.update(sample):
            gap_s = sample.time_s - (self.dropouts.last_valid_s or sample.time_s)
            raise ProcedureAbortError(f"tracker dropout: no valid marker frame for {gap_s:.3f} s "
                                 f"(limit {self.dropouts.max_gap_s:.3f} s)")

    def extensions_m(self, sliders_m: ArrayLike, pose_m: ArrayLike) -> Array:
        """Spring extensions (3,) (m) of measured sliders (6,) (m) at pose (2,) (m); aborts
        on a slack or over-extended cable."""
        s = np.asarray(sliders_m, dtype=float)
        extensions = spring_extensions(self.params, s[:3], s[3:], pose_m)
        for i, e in enumerate(extensions, start=1):
            if e <= self.slack_extension_m:
                raise ProcedureAbortError(f"cable {i} slack: spring extension {e * 1e3:.1f} mm "
                                     f"from the measured sliders and end-effector pose")
            if e >= self.over_extension_m:
                maximum = self.params.max_spring_extension_m
                raise ProcedureAbortError(
                    f"cable {i} over-extended: spring extension {e * 1e3:.1f} mm from the "
                    f"model, within its uncertainty ({(maximum - self.over_extension_m) * 1e3:.1f}"
                    f" mm) of the {maximum * 1e3:g} mm the spring allows")
        return extensions
