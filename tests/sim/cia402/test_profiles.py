"""Trapezoidal profile and velocity ramp: they end where asked, within their limits."""

from __future__ import annotations

import itertools

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim.cia402.profiles import TrapezoidProfile, VelocityRamp

DT = 1e-3


def _trace(profile: TrapezoidProfile, max_steps: int = 200_000) -> list[tuple[float, float]]:
    trace = [(profile.position_rad, profile.velocity_rad_s)]
    while not profile.done:
        profile.advance(DT)
        trace.append((profile.position_rad, profile.velocity_rad_s))
        assert len(trace) < max_steps
    return trace


def test_rest_to_rest_move_takes_the_trapezoid_time():
    profile = TrapezoidProfile(0.0, 0.0, 10.0, 5.0, 10.0, 5.0)
    trace = _trace(profile)
    # 0.5 s up, 1 s down, cruise (10 - 1.25 - 2.5) / 5 = 1.25 s: 2.75 s
    assert (len(trace) - 1) * DT == pytest.approx(2.75, abs=DT)
    assert max(v for _, v in trace) == pytest.approx(5.0)


def test_short_move_is_a_triangle():
    trace = _trace(TrapezoidProfile(0.0, 0.0, -1.0, 100.0, 4.0, 4.0))
    assert min(v for _, v in trace) == pytest.approx(-2.0, abs=4 * DT)
    assert trace[-1] == (-1.0, 0.0)


@settings(max_examples=60, deadline=None)
@given(start=st.floats(-5, 5), velocity=st.floats(-8, 8), target=st.floats(-5, 5),
       max_speed=st.floats(0.5, 6), accel=st.floats(1, 40), decel=st.floats(1, 40))
def test_any_move_ends_at_rest_on_target_within_its_limits(start, velocity, target, max_speed,
                                                           accel, decel):
    trace = _trace(TrapezoidProfile(start, velocity, target, max_speed, accel, decel))
    assert trace[-1] == (target, 0.0)
    speed_bound = max(max_speed, abs(velocity)) + 1e-9
    assert all(abs(v) <= speed_bound for _, v in trace)
    rate_bound = max(accel, decel) * DT * (1 + 1e-9) + 1e-12
    assert all(abs(b[1] - a[1]) <= rate_bound for a, b in itertools.pairwise(trace))
    step_bound = speed_bound * DT * (1 + 1e-4) + 1e-9  # no jump, not even onto the target
    assert all(abs(b[0] - a[0]) <= step_bound for a, b in itertools.pairwise(trace))


def test_velocity_ramp_uses_acceleration_up_and_deceleration_down():
    ramp = VelocityRamp(0.0, 10.0, 100.0, 20.0)
    for _ in range(50):
        ramp.advance(DT)
    assert ramp.velocity_rad_s == pytest.approx(5.0) and not ramp.done
    for _ in range(60):
        ramp.advance(DT)
    assert ramp.done and ramp.velocity_rad_s == 10.0
    ramp.target_rad_s = -10.0
    for _ in range(500):
        ramp.advance(DT)
    assert ramp.velocity_rad_s == pytest.approx(0.0, abs=1e-9)
    for _ in range(50):  # speeding up again, the other way: acceleration
        ramp.advance(DT)
    assert ramp.velocity_rad_s == pytest.approx(-5.0, abs=0.1)  # the zero crossing step brakes
