"""Device units <-> SI."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from protocols.units import DriveUnits, RatedTorqueUnit, VelocityUnit

# Reference DCF: 0x6076 = 512871 (micro-N m) for its 0.51 N m motor, 0x3000:05 = 3200 increments.
EPOS4 = DriveUnits(increments_per_rev=3200, rated_torque_uNm=512871)


def test_rated_torque_is_micro_newton_metre() -> None:
    assert EPOS4.rated_torque_nm == pytest.approx(0.512871)
    assert EPOS4.nm_to_permille(0.512871) == 1000
    assert EPOS4.nm_to_permille(-0.25) == -487
    assert EPOS4.permille_to_nm(2000) == pytest.approx(1.025742)


def test_position_in_increments_of_the_motor_shaft() -> None:
    assert EPOS4.rad_to_increments(2 * math.pi) == 3200
    assert EPOS4.rad_to_increments(-math.pi / 2) == -800
    assert EPOS4.increments_to_rad(1600) == pytest.approx(math.pi)


def test_velocity_in_rpm_and_acceleration_in_rpm_per_s() -> None:
    assert EPOS4.rad_s_to_rpm(2 * math.pi) == 60
    assert EPOS4.rpm_to_rad_s(3000) == pytest.approx(100 * math.pi)
    assert EPOS4.rad_s_to_rpm(100.0, 0x6081) == 955
    assert EPOS4.rad_s2_to_rpm_s(2 * math.pi * 10) == 600
    assert EPOS4.rpm_s_to_rad_s2(600) == pytest.approx(20 * math.pi)


def test_rated_torque_in_the_unit_of_the_drive() -> None:
    assert EPOS4.rated_torque_value(RatedTorqueUnit.MICRO_NM) == 512871
    assert EPOS4.rated_torque_value(RatedTorqueUnit.MILLI_NM) == 513


def test_velocity_in_increments_per_s_as_cia402_has_it() -> None:
    scale = EPOS4.velocity_scale(VelocityUnit.INCREMENTS_PER_S)
    assert scale.to_device(2 * math.pi) == 3200
    assert scale.to_rad_s(-1600) == pytest.approx(-math.pi)
    assert scale.acceleration_to_device(4 * math.pi, 0x6083) == 6400
    assert scale.acceleration_to_rad_s2(3200) == pytest.approx(2 * math.pi)
    with pytest.raises(ValueError, match=r"0x6081 profile velocity: .* increments/s outside"):
        scale.to_device(-1.0, 0x6081)
    rpm = EPOS4.velocity_scale(VelocityUnit.RPM)
    assert rpm.to_device(2 * math.pi) == EPOS4.rad_s_to_rpm(2 * math.pi) == 60


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: EPOS4.nm_to_permille(20.0), "0x6071 target torque: .* outside INTEGER16"),
        (lambda: EPOS4.nm_to_permille(-0.1, 0x6072), "0x6072 max torque: .* UNSIGNED16"),
        (lambda: EPOS4.rad_s_to_rpm(-1.0, 0x6081), "0x6081 profile velocity"),
        (lambda: EPOS4.rad_s_to_rpm(math.nan), "0x60FF target velocity: nan"),
        (lambda: EPOS4.rad_s2_to_rpm_s(math.inf), "0x6083 profile acceleration"),
        (lambda: EPOS4.rad_to_increments(1e7), "0x607A target position"),
        (lambda: EPOS4.rad_to_increments(-1.0, 0x6065), "0x6065 following error window"),
        (lambda: EPOS4.rad_to_increments(1.0, 0x6071), "0x6071 takes no value in increments"),
    ],
)
def test_out_of_range_values_name_the_object(call, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        call()


@pytest.mark.parametrize(
    "kwargs",
    [
        {"increments_per_rev": 0, "rated_torque_uNm": 1},
        {"increments_per_rev": 1, "rated_torque_uNm": 0},
    ],
)
def test_scale_factors_must_be_positive(kwargs: dict) -> None:
    with pytest.raises(ValueError, match="positive"):
        DriveUnits(**kwargs)


units = st.builds(DriveUnits, st.integers(1, 1 << 20), st.integers(1000, 10**8))


@given(units, st.integers(-(2**31), 2**31 - 1))
def test_increments_round_trip(u: DriveUnits, increments: int) -> None:
    assert u.rad_to_increments(u.increments_to_rad(increments)) == increments


@given(units, st.integers(-(2**31), 2**31 - 1))
def test_rpm_round_trip(u: DriveUnits, rpm: int) -> None:
    assert u.rad_s_to_rpm(u.rpm_to_rad_s(rpm)) == rpm
    assert u.rad_s2_to_rpm_s(u.rpm_s_to_rad_s2(abs(rpm))) == abs(rpm)


@given(units, st.integers(-(2**15), 2**15 - 1))
def test_permille_round_trip(u: DriveUnits, permille: int) -> None:
    assert u.nm_to_permille(u.permille_to_nm(permille)) == permille


@given(units, st.floats(-10.0, 10.0))
def test_si_round_trip_within_one_increment(u: DriveUnits, angle_rad: float) -> None:
    resolution = 2 * math.pi / u.increments_per_rev
    back = u.increments_to_rad(u.rad_to_increments(angle_rad))
    assert abs(back - angle_rad) <= resolution / 2 + 1e-12
