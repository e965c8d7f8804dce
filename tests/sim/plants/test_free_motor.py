"""FreeMotorPlant: inertia, viscous and Coulomb friction (stiction), end stops, sensors."""

from __future__ import annotations

import math

import pytest

from sim.plants.free_motor import FreeMotorParams, FreeMotorPlant

J = 1e-4  # kg m^2
DT = 1e-4  # s


def _plant(**params) -> FreeMotorPlant:
    return FreeMotorPlant([FreeMotorParams(inertia_kg_m2=J, **params)])


def _run(plant: FreeMotorPlant, torque_nm: float, seconds: float) -> None:
    for _ in range(round(seconds / DT)):
        plant.step(DT, [torque_nm])


def test_torque_below_coulomb_friction_does_not_move_the_shaft():
    plant = _plant(coulomb_nm=0.01, viscous_nm_s_per_rad=0.0)
    _run(plant, 0.0099, 0.5)
    assert plant.axis_velocity_rad_s(0) == 0.0 and plant.axis_position_rad(0) == 0.0


def test_torque_above_coulomb_friction_accelerates_by_the_difference():
    plant = _plant(coulomb_nm=0.01, viscous_nm_s_per_rad=0.0)
    _run(plant, 0.03, 0.5)
    assert plant.axis_velocity_rad_s(0) == pytest.approx(0.02 / J * 0.5, rel=1e-9)
    assert plant.axis_position_rad(0) == pytest.approx(0.5 * 0.02 / J * 0.25, rel=1e-3)
    assert plant.time_s == pytest.approx(0.5)


def test_coasting_stops_and_stays_stopped():
    plant = _plant(coulomb_nm=0.01, viscous_nm_s_per_rad=1e-4)
    plant.set_state(0, 0.0, 50.0)
    _run(plant, 0.0, 2.0)
    assert plant.axis_velocity_rad_s(0) == 0.0
    # viscous + Coulomb deceleration: the stop comes before the Coulomb-only time 0.5 s
    time_constant = J / 1e-4
    expected_s = time_constant * math.log(1 + 50.0 * 1e-4 / 0.01)
    stopped = _plant(coulomb_nm=0.01, viscous_nm_s_per_rad=1e-4)
    stopped.set_state(0, 0.0, 50.0)
    _run(stopped, 0.0, expected_s * 0.98)
    assert stopped.axis_velocity_rad_s(0) > 0.0


def test_end_stops_hold_the_shaft():
    plant = _plant(stop_low_rad=-0.1, stop_high_rad=0.2)
    _run(plant, 0.05, 0.3)
    assert plant.axis_position_rad(0) == 0.2 and plant.axis_velocity_rad_s(0) == 0.0
    _run(plant, -0.05, 0.3)
    assert plant.axis_position_rad(0) == -0.1


def test_sensors_truth_and_names():
    plant = FreeMotorPlant([FreeMotorParams(), FreeMotorParams(inertia_kg_m2=2e-5)],
                           names=("left", "right"))
    plant.step(DT, [0.01, -0.02])
    assert plant.read_sensor("right_torque_nm") == -0.02
    assert plant.read_sensor("left_velocity_rad_s") == plant.axis_velocity_rad_s(0) > 0.0
    assert plant.read_sensor("right_angle_rad") == plant.axis_position_rad(1) < 0.0
    with pytest.raises(KeyError, match="no sensor 'force_n'"):
        plant.read_sensor("force_n")
    truth = plant.truth()
    assert truth["axes"]["right"]["inertia_kg_m2"] == 2e-5
    assert "nothing to do" in plant.operator_action("clamp the output")


def test_invalid_parameters_are_refused():
    with pytest.raises(ValueError, match="inertia"):
        FreeMotorParams(inertia_kg_m2=0.0)
    with pytest.raises(ValueError, match="end stops"):
        FreeMotorParams(stop_low_rad=1.0, stop_high_rad=0.0)
    with pytest.raises(ValueError, match="axis names"):
        FreeMotorPlant([FreeMotorParams()], names=("a", "b"))


def test_a_cycle_in_one_call_is_the_same_as_substep_by_substep():
    params = [FreeMotorParams(inertia_kg_m2=J, coulomb_nm=0.002, viscous_nm_s_per_rad=1e-4,
                              stop_low_rad=-0.05, stop_high_rad=0.05),
              FreeMotorParams(inertia_kg_m2=2 * J)]
    stepped, whole = FreeMotorPlant(params), FreeMotorPlant(params)
    at_stop = 0
    for cycle in range(400):
        series = [[0.03 * math.sin(0.05 * cycle) + 1e-3 * k for k in range(10)],
                  [-0.004 + 1e-4 * k for k in range(10)]]
        for k in range(10):
            stepped.step(DT, [series[0][k], series[1][k]])
        whole.advance(DT, series)
        at_stop += abs(whole.axis_position_rad(0)) == 0.05
    for axis in range(2):
        assert whole.axis_position_rad(axis) == stepped.axis_position_rad(axis)
        assert whole.axis_velocity_rad_s(axis) == stepped.axis_velocity_rad_s(axis)
        assert whole.read_sensor(f"motor{axis + 1}_torque_nm") == stepped.read_sensor(
            f"motor{axis + 1}_torque_nm")
    assert whole.time_s == stepped.time_s
    assert at_stop > 10  # it rested on a stop on the way
