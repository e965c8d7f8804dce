"""Simulated motion-capture tracker (OptiTrack-like) watching the cable robot's end-effector.

Frames are captured on the plant's clock at `rate_hz` (at the first plant step at or after each
frame time), get seeded Gaussian noise, and become visible to `poll` `latency_s` after capture.
Dropouts (marker occlusion) start at a frame with `dropout_probability` and last
`dropout_length_frames` frames; a dropped frame is delivered with valid False and NaN position.
The sample is `protocols.tracking.TrackerSample`, so this source satisfies the
`drivers.tracker.Tracker` protocol the runtime hands a procedure.
"""

from __future__ import annotations

import math
import random
from collections import deque
from collections.abc import Callable
from typing import Protocol

from pydantic import BaseModel, ConfigDict, Field

from protocols.tracking import TrackerSample


class TrackerParams(BaseModel):
    """Frame rate, latency, noise and dropouts of the simulated tracker."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    rate_hz: float = Field(120.0, gt=0.0)
    latency_s: float = Field(0.008, ge=0.0)  # capture to delivery
    noise_std_m: float = Field(0.0002, ge=0.0)  # per axis
    dropout_probability: float = Field(0.0, ge=0.0, le=1.0)  # per frame, starts a dropout
    dropout_length_frames: int = Field(3, ge=1)
    seed: int = 0


class PoseSource(Protocol):
    """What the tracker needs from a plant: its clock, the pose sensors and a step hook."""

    time_s: float

    def read_sensor(self, name: str) -> float:
        """A sensor quantity in SI (the end-effector position "ee_x_m", "ee_y_m")."""
        ...

    def add_step_listener(self, listener: Callable[[], None]) -> None:
        """Call `listener` after every plant step."""
        ...


class SimulatedTracker:
    """Tracker driver backed by a plant's true end-effector position ("ee_x_m", "ee_y_m")."""

    def __init__(self, plant: PoseSource, params: TrackerParams | None = None) -> None:
        self.params = params or TrackerParams()
        self._plant = plant
        self._rng = random.Random(self.params.seed)
        self._period_s = 1.0 / self.params.rate_hz
        self._frame = 0
        self._next_capture_s = plant.time_s
        self._dropout_left = 0
        self._in_flight: deque[tuple[float, TrackerSample]] = deque()
        self._latest = TrackerSample(plant.time_s, math.nan, math.nan, False)
        plant.add_step_listener(self._on_step)

    def poll(self) -> TrackerSample:
        """The newest frame delivered by now (plant time); invalid before the first one."""
        now = self._plant.time_s
        in_flight = self._in_flight
        while in_flight and in_flight[0][0] <= now:
            self._latest = in_flight.popleft()[1]
        return self._latest

    def _on_step(self) -> None:
        """Capture a frame when the plant clock reaches the next frame time."""
        now = self._plant.time_s
        if now < self._next_capture_s:
            return
        self._in_flight.append((now + self.params.latency_s, self._capture(now)))
        self._frame = max(self._frame + 1, math.floor(now / self._period_s) + 1)
        self._next_capture_s = self._frame * self._period_s

    def _capture(self, now: float) -> TrackerSample:
        """One frame at plant time `now` (s): noisy pose, or a dropped frame."""
        p = self.params
        if self._dropout_left == 0 and self._rng.random() < p.dropout_probability:
            self._dropout_left = p.dropout_length_frames
        if self._dropout_left > 0:
            self._dropout_left -= 1
            return TrackerSample(now, math.nan, math.nan, False)
        x = self._plant.read_sensor("ee_x_m") + self._rng.gauss(0.0, p.noise_std_m)
        y = self._plant.read_sensor("ee_y_m") + self._rng.gauss(0.0, p.noise_std_m)
        return TrackerSample(now, x, y, True)
