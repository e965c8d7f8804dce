"""SliderAxis: the metre API over an EPOS4 drive on the simulated bench; limits before the bus."""

from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import sim.epos.drive as sim_epos
import sim.plants.free_motor as free_motor
from drivers.drive_config import DriveConfig
from drivers.drive_limits import DriveLimits
from drivers.epos import Epos4Drive
from drivers.errors import SafetyLimitError
from drivers.slider import SliderAxis
from drivers.slider_limits import SliderGeometry, SliderLimits
from protocols.cia402 import Mode, State
from protocols.od import EPOS4_EDS_PATH, load_od
from protocols.units import DriveUnits

NODE_ID = 11
UNITS = DriveUnits(increments_per_rev=4096, rated_torque_uNm=500_000)
GEOMETRY = SliderGeometry(lead_m_per_rev=0.005, gear_ratio=4.0, zero_m=0.040)
# 5.03 rad of motor shaft per mm
LIMITS = SliderLimits(travel_m=(0.040, 0.320), max_speed_m_s=0.050, torque_nm=0.5)


@pytest.fixture
def slider(lockstep_bench):
    """(configured slider at 40 mm, lockstep clock, frames transmitted)."""
    sent = []
    _, network, clock = lockstep_bench(
        [sim_epos.VirtualEpos4(NODE_ID, 0)],
        free_motor.FreeMotorPlant([free_motor.FreeMotorParams()]),
        on_frame=lambda msg, tx: sent.append(msg) if tx else None)
    drive = Epos4Drive(network, NODE_ID, load_od(EPOS4_EDS_PATH, NODE_ID), UNITS,
                       LIMITS.drive_limits(GEOMETRY),
                       DriveConfig(profile_acceleration_rad_s2=2000.0,
                                   profile_deceleration_rad_s2=2000.0))
    axis = SliderAxis(drive, GEOMETRY, LIMITS)
    axis.configure()
    clock.add(axis)
    return axis, clock, sent


def test_drive_limits_come_from_travel_and_speed(slider):
    axis, _, _ = slider
    assert axis.geometry.rad_per_m == pytest.approx(2 * math.pi * 4.0 / 0.005)
    low, high = axis.limits.position_rad
    assert (low, high) == pytest.approx((0.0, 0.280 * axis.geometry.rad_per_m))
    assert axis.limits.velocity_rad_s == pytest.approx(0.050 * axis.geometry.rad_per_m)


def test_home_then_profile_move_in_metres(slider):
    axis, clock, _ = slider
    axis.home_m(37, 0.010, 0.001, 0.100, timeout_s=0.5, step=clock.step)
    assert axis.position_m == pytest.approx(0.040, abs=1e-5)
    axis.move_to_m(0.060, 0.040, timeout_s=2.0, step=clock.step)
    assert axis.position_m == pytest.approx(0.060, abs=2e-5)
    assert axis.velocity_m_s == pytest.approx(0.0, abs=5e-4)


def test_csp_set_points_in_metres(slider):
    axis, clock, _ = slider
    axis.set_mode(Mode.CSP)
    axis.enable()
    for k in range(1, 101):
        clock.step(lambda k=k: axis.set_target_m(0.040 + 1e-5 * k))  # 10 mm/s
    clock.run(100)
    assert axis.position_m == pytest.approx(0.041, abs=1e-5)


def test_the_drive_api_is_delegated(slider):
    axis, clock, _ = slider
    assert axis.node_id == NODE_ID and axis.expected_tpdo_cob_ids == (0x18B, 0x28B)
    assert axis.tpdos == axis.drive.tpdos and axis.rpdos == axis.drive.rpdos
    axis.set_mode(Mode.CSP)
    axis.enable()
    clock.step()
    assert axis.fresh and axis.state is State.OPERATION_ENABLED and axis.mode is Mode.CSP
    assert axis.position_rad == axis.drive.position_rad
    axis.safe_stop(step=clock.step)
    assert axis.state is State.SWITCH_ON_DISABLED


def test_a_drive_with_wider_limits_than_the_slider_is_refused(bus_pair):
    from drivers.network import MasterNetwork

    wide = DriveLimits(position_rad=(-1.0, 2000.0), velocity_rad_s=100.0, torque_nm=0.5)
    drive = Epos4Drive(MasterNetwork(bus_pair[0]), NODE_ID, load_od(EPOS4_EDS_PATH, NODE_ID),
                       UNITS, wide)
    with pytest.raises(ValueError, match=r"node 11: drive limits .* are wider than the slider's"):
        SliderAxis(drive, GEOMETRY, LIMITS)


def test_geometry_goes_through_gear_and_lead():
    # 40 mm per output rev, 4 motor revs per output rev: 10 mm per motor rev, 2048 counts.
    geometry = SliderGeometry(lead_m_per_rev=0.040, gear_ratio=4.0)
    units = DriveUnits(increments_per_rev=2048, rated_torque_uNm=100000)
    assert units.rad_to_increments(geometry.motor_rad(0.010)) == 2048
    assert geometry.position_m(units.increments_to_rad(-4096)) == pytest.approx(-0.020)
    assert geometry.rad_per_m == pytest.approx(2 * math.pi * 100)
    assert SliderGeometry(0.008, zero_m=0.211).position_m(0.0) == 0.211


@pytest.mark.parametrize("kwargs", [{"lead_m_per_rev": 0.0}, {"lead_m_per_rev": -1.0},
                                    {"lead_m_per_rev": 0.01, "gear_ratio": 0.0}])
def test_geometry_needs_a_positive_lead_and_gear(kwargs):
    with pytest.raises(ValueError, match="positive"):
        SliderGeometry(**kwargs)


@given(st.floats(0.0001, 1.0), st.floats(0.01, 1000), st.integers(1, 1 << 20),
       st.integers(-(2**31), 2**31 - 1))
def test_increments_round_trip_through_metres(lead, gear, increments_per_rev, increments):
    geometry = SliderGeometry(lead, gear)
    units = DriveUnits(increments_per_rev, 1000)
    position_m = geometry.position_m(units.increments_to_rad(increments))
    assert units.rad_to_increments(geometry.motor_rad(position_m)) == increments


outside_travel = st.one_of(st.floats(max_value=0.039999, allow_nan=False),
                           st.floats(min_value=0.320001, allow_nan=False), st.just(math.nan))
too_fast = st.one_of(st.floats(min_value=0.050001, allow_infinity=False),
                     st.floats(max_value=-0.050001, allow_infinity=False), st.just(math.nan))


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(position_m=outside_travel, speed_m_s=too_fast)
def test_travel_and_speed_limits_in_metres_never_reach_the_bus(slider, position_m, speed_m_s):
    axis, _, sent = slider
    before = len(sent)
    with pytest.raises(SafetyLimitError, match=r"slider position .* m exceeds the safety limit "
                                               r"\[0\.04, 0\.32\] m"):
        axis.set_target_m(position_m)
    with pytest.raises(SafetyLimitError, match="slider position"):
        axis.move_to_m(position_m)
    with pytest.raises(SafetyLimitError, match=r"slider speed .* m/s"):
        axis.move_to_m(0.100, speed_m_s)
    with pytest.raises(SafetyLimitError, match="slider speed"):
        axis.home_m(37, speed_m_s, 0.001, 0.010)
    assert len(sent) == before
