"""Motion-capture tracker interface (planar pose of a marker) and dropout detection.

A tracker is not a CAN node: a real one streams over the network (OptiTrack-like), a simulated
one is served by the runtime from the plant. Both satisfy `Tracker`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

from protocols.tracking import TrackerSample


@runtime_checkable
class Tracker(Protocol):
    """A source of tracker samples; `poll` returns the newest one."""

    def poll(self) -> TrackerSample:
        """The newest sample (pose in m, its time in s, and whether the marker was seen)."""
        ...


@dataclass
class DropoutDetector:
    """Finds dropouts: intervals without a valid sample longer than `max_gap_s` (s).

    Feed every sample to `update`. A finished dropout is listed in `dropouts` as (last valid
    time, next valid time) in s; before the first valid sample, the first sample's time counts
    as the last valid one, so a tracker that starts blind is in a dropout too.
    """

    max_gap_s: float
    dropouts: list[tuple[float, float]] = field(default_factory=list)
    last_valid_s: float | None = None

    def update(self, sample: TrackerSample) -> bool:
        """Account for one sample; True while the tracker is in a dropout."""
        if self.last_valid_s is None:
            self.last_valid_s = sample.time_s
        gap_s = sample.time_s - self.last_valid_s
        if not sample.valid:
            return gap_s > self.max_gap_s
        if gap_s > self.max_gap_s:
            self.dropouts.append((self.last_valid_s, sample.time_s))
        self.last_valid_s = sample.time_s
        return False

    def longest_gap_s(self) -> float:
        """Longest finished dropout (s), 0 when there was none."""
        return max((end - start for start, end in self.dropouts), default=0.0)
