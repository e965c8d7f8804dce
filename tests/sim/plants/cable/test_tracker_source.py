"""Simulated motion-capture tracker: rate, latency, noise, dropouts, determinism."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from sim.plants.cable.params import CablePlantParams, DisturbanceParams
from sim.plants.cable.plant import CablePlant
from sim.plants.cable.tracker_source import SimulatedTracker, TrackerParams, TrackerSample

STEP_S = 1e-4


class CirclingMarker:
    """A pose source whose marker circles at 1 rad/s with radius 0.05 m (exact, no physics)."""

    def __init__(self) -> None:
        self.time_s = 0.0
        self._listeners: list[Callable[[], None]] = []

    @staticmethod
    def pose_m(time_s: float) -> tuple[float, float]:
        return 0.05 * math.cos(time_s), 0.05 * math.sin(time_s)

    def read_sensor(self, name: str) -> float:
        x, y = self.pose_m(self.time_s)
        return {"ee_x_m": x, "ee_y_m": y}[name]

    def add_step_listener(self, listener: Callable[[], None]) -> None:
        self._listeners.append(listener)

    def step(self) -> None:
        self.time_s += STEP_S
        for listener in self._listeners:
            listener()


def record(params: TrackerParams, seconds: float) -> tuple[list[TrackerSample], list[float]]:
    """Frames polled every plant step, each with the plant time it was first seen (s)."""
    marker = CirclingMarker()
    tracker = SimulatedTracker(marker, params)
    samples: list[TrackerSample] = []
    seen_s: list[float] = []
    for _ in range(round(seconds / STEP_S)):
        marker.step()
        sample = tracker.poll()
        if sample.time_s > 0.0 and (not samples or sample.time_s != samples[-1].time_s):
            samples.append(sample)
            seen_s.append(marker.time_s)
    return samples, seen_s


def test_frames_arrive_at_the_rate_after_the_latency() -> None:
    params = TrackerParams(rate_hz=120.0, latency_s=0.008, noise_std_m=0.0)
    samples, seen_s = record(params, 2.0)
    frames = samples
    assert len(frames) == pytest.approx(2.0 * 120.0, abs=2)
    intervals = np.diff([s.time_s for s in frames])
    assert intervals.mean() == pytest.approx(1.0 / 120.0, rel=1e-3)
    assert np.all(np.abs(intervals - 1.0 / 120.0) <= STEP_S + 1e-9)
    delays = np.array(seen_s) - np.array([s.time_s for s in frames])
    assert np.all(delays >= 0.008 - 1e-9)
    assert np.all(delays <= 0.008 + STEP_S + 1e-9)
    for s in frames:  # the pose is the one at the capture time, not at delivery
        assert (s.x_m, s.y_m) == pytest.approx(CirclingMarker.pose_m(s.time_s), abs=1e-12)


def test_noise_has_the_configured_spread() -> None:
    samples, _ = record(TrackerParams(noise_std_m=0.0005, latency_s=0.0), 10.0)
    errors = np.array([np.subtract((s.x_m, s.y_m), CirclingMarker.pose_m(s.time_s))
                       for s in samples if s.valid])
    assert len(errors) > 1000
    assert np.abs(errors.mean(axis=0)).max() < 4.0 * 0.0005 / math.sqrt(len(errors))
    assert errors.std(axis=0) == pytest.approx([0.0005, 0.0005], rel=0.08)


def test_dropouts_come_in_bursts_at_the_configured_rate() -> None:
    params = TrackerParams(dropout_probability=0.05, dropout_length_frames=3, latency_s=0.0)
    samples, _ = record(params, 20.0)
    valid = np.array([s.valid for s in samples])
    p, length = 0.05, 3
    expected = p * length / (1.0 - p + p * length)
    assert (~valid).mean() == pytest.approx(expected, abs=0.025)
    runs = np.diff(np.flatnonzero(np.diff(np.r_[1, valid.astype(int), 1])))[::2]
    finished = runs if valid[-1] else runs[:-1]  # the recording may cut the last dropout short
    assert finished.size > 50 and np.all(finished % length == 0)
    assert all(math.isnan(s.x_m) for s in samples if not s.valid)


def test_before_the_first_frame_the_sample_is_invalid() -> None:
    marker = CirclingMarker()
    tracker = SimulatedTracker(marker, TrackerParams(latency_s=0.01))
    marker.step()
    first = tracker.poll()
    assert not first.valid and first.time_s == 0.0


def test_same_seed_same_samples() -> None:
    params = TrackerParams(noise_std_m=0.001, dropout_probability=0.1, seed=3)
    assert record(params, 0.5) == record(params, 0.5)
    assert record(params, 0.5) != record(params.model_copy(update={"seed": 4}), 0.5)


def test_tracks_the_cable_plant_end_effector() -> None:
    plant = CablePlant(CablePlantParams(disturbance=DisturbanceParams(constant_n=(0.3, 0.0),
                                                                      random_std_n=0.0)))
    tracker = SimulatedTracker(plant, TrackerParams(noise_std_m=0.0, latency_s=0.004))
    poses: dict[float, tuple[float, float]] = {}
    plant.add_step_listener(lambda: poses.update(
        {plant.time_s: (plant.read_sensor("ee_x_m"), plant.read_sensor("ee_y_m"))}))
    frames = set()
    for _ in range(1000):
        plant.step(2e-4, (0.0,) * 6)
        frames.add(tracker.poll())
    valid = [f for f in frames if f.valid]
    assert len(valid) == pytest.approx(0.2 * 120.0 - 0.004 * 120.0, abs=1.5)
    assert all((f.x_m, f.y_m) == poses[f.time_s] for f in valid)
    assert len({f.x_m for f in valid}) > 10  # the end-effector slid under the force
