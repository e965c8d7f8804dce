"""SliderAxis: the mm API over an EPOS drive on the simulated bench; limits before the bus."""

from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import sim.epos.drive as sim_epos
import sim.plants.free_motor as free_motor
from drivers.epos import DriveConfig
from drivers.errors import SafetyLimitError
from drivers.slider import SliderAxis, SliderLimits
from protocols.cia402 import Mode
from protocols.od import EPOS4_EDS_PATH, load_od
from protocols.units import DriveUnits

NODE_ID = 11
UNITS = DriveUnits(increments_per_rev=4096, rated_torque_uNm=500_000, gear_ratio=4.0,
                   mm_per_rev=5.0)  # 5.03 rad of motor shaft per mm
LIMITS = SliderLimits(travel_mm=(40.0, 320.0), speed_mm_s=50.0, torque_nm=0.5, zero_mm=40.0)


@pytest.fixture
def slider(lockstep_bench):
    """(configured slider at 40 mm, lockstep clock, frames transmitted)."""
    sent = []
    _, network, clock = lockstep_bench(
        [sim_epos.VirtualEpos4(NODE_ID, 0)],
        free_motor.FreeMotorPlant([free_motor.FreeMotorParams()]),
        on_frame=lambda msg, tx: sent.append(msg) if tx else None)
    axis = SliderAxis(network, NODE_ID, load_od(EPOS4_EDS_PATH, NODE_ID), UNITS, LIMITS,
                      DriveConfig(profile_acceleration_rad_s2=2000.0,
                                  profile_deceleration_rad_s2=2000.0))
    axis.configure()
    clock.add(axis)
    return axis, clock, sent


def test_drive_limits_come_from_travel_and_speed(slider):
    axis, _, _ = slider
    assert axis.rad_per_mm == pytest.approx(2 * math.pi * 4.0 / 5.0)
    low, high = axis.limits.position_rad
    assert (low, high) == pytest.approx((0.0, 280.0 * axis.rad_per_mm))
    assert axis.limits.velocity_rad_s == pytest.approx(50.0 * axis.rad_per_mm)


def test_home_then_profile_move_in_mm(slider):
    axis, clock, _ = slider
    axis.home_mm(37, 10.0, 1.0, 100.0, timeout_s=0.5, step=clock.step)
    assert axis.position_mm == pytest.approx(40.0, abs=0.01)
    axis.move_to_mm(60.0, 40.0, timeout_s=2.0, step=clock.step)
    assert axis.position_mm == pytest.approx(60.0, abs=0.02)
    assert axis.velocity_mm_s == pytest.approx(0.0, abs=0.5)


def test_csp_set_points_in_mm(slider):
    axis, clock, _ = slider
    axis.set_mode(Mode.CSP)
    axis.enable()
    for k in range(1, 101):
        clock.step(lambda k=k: axis.set_target_mm(40.0 + 0.01 * k))  # 10 mm/s
    clock.run(100)
    assert axis.position_mm == pytest.approx(41.0, abs=0.01)


outside_travel = st.one_of(st.floats(max_value=39.999, allow_nan=False),
                           st.floats(min_value=320.001, allow_nan=False), st.just(math.nan))
too_fast = st.one_of(st.floats(min_value=50.001, allow_infinity=False),
                     st.floats(max_value=-50.001, allow_infinity=False), st.just(math.nan))


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(position_mm=outside_travel, speed_mm_s=too_fast)
def test_travel_and_speed_limits_in_mm_never_reach_the_bus(slider, position_mm, speed_mm_s):
    axis, _, sent = slider
    before = len(sent)
    with pytest.raises(SafetyLimitError, match=r"slider position .* mm exceeds the safety limit "
                                               r"\[40, 320\] mm"):
        axis.set_target_mm(position_mm)
    with pytest.raises(SafetyLimitError, match="slider position"):
        axis.move_to_mm(position_mm)
    with pytest.raises(SafetyLimitError, match=r"slider speed .* mm/s"):
        axis.move_to_mm(100.0, speed_mm_s)
    with pytest.raises(SafetyLimitError, match="slider speed"):
        axis.home_mm(37, speed_mm_s, 1.0, 10.0)
    assert len(sent) == before
