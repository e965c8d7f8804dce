"""Tracker interface and dropout detection."""

from __future__ import annotations

import math

from drivers.tracker import DropoutDetector, Tracker, TrackerSample


def sample(time_s: float, valid: bool = True) -> TrackerSample:
    return TrackerSample(time_s, 0.0 if valid else math.nan, 0.0 if valid else math.nan, valid)


def test_short_gaps_are_tolerated_long_ones_recorded():
    detector = DropoutDetector(max_gap_s=0.025)
    states = [detector.update(sample(t, valid)) for t, valid in [
        (0.00, True), (0.01, False), (0.02, True),                 # 10 ms hole: fine
        (0.03, False), (0.04, False), (0.05, False), (0.06, True),  # 40 ms without a fix
    ]]
    assert states == [False, False, False, False, False, True, False]
    assert detector.dropouts == [(0.02, 0.06)]
    assert math.isclose(detector.longest_gap_s(), 0.04)


def test_a_tracker_that_starts_blind_is_in_dropout():
    detector = DropoutDetector(max_gap_s=0.01)
    assert [detector.update(sample(t, False)) for t in (0.0, 0.005, 0.02)] == [False, False,
                                                                             True]
    detector.update(sample(0.03))
    assert detector.dropouts == [(0.0, 0.03)]


def test_any_object_with_poll_is_a_tracker():
    class Fixed:
        def poll(self) -> TrackerSample:
            return sample(1.0)

    tracker: Tracker = Fixed()
    assert tracker.poll().valid
