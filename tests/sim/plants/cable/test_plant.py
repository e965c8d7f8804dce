"""Simulated elastic mobile cable robot: statics against the model, friction, fixtures, limits."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from models import cable_robot as model
from sim.plant import PlantLimitError
from sim.plants.cable.params import (
    CablePlantParams,
    DisturbanceParams,
    EndEffectorParams,
    FrictionParams,
    SliderParams,
)
from sim.plants.cable.plant import AXES, CablePlant, split_sliders

NO_FRICTION = FrictionParams(static_n=0.0, coulomb_n=0.0, viscous_n_s_per_m=0.0)
LOCKED = FrictionParams(static_n=1e4, coulomb_n=1e4, viscous_n_s_per_m=0.0)  # braked sliders
QUIET = DisturbanceParams(random_std_n=0.0)
ZERO_TORQUE = (0.0,) * 6


def plant_with(**changes: object) -> CablePlant:
    """A plant whose parameters differ from the defaults by `changes` (sub-models or fields)."""
    return CablePlant(CablePlantParams(**{"disturbance": QUIET, **changes}))


def run(plant: CablePlant, seconds: float, dt_s: float,
        torques_nm: tuple[float, ...] = ZERO_TORQUE) -> None:
    """Step `plant` for `seconds` (s) at `dt_s` (s) under constant torques (N m)."""
    for _ in range(round(seconds / dt_s)):
        plant.step(dt_s, torques_nm)


def ee_m(plant: CablePlant) -> np.ndarray:
    """End-effector position (m) as the tracker sensors report it."""
    return np.array([plant.read_sensor("ee_x_m"), plant.read_sensor("ee_y_m")])


@pytest.mark.parametrize("sliders_m", [
    (0.211, 0.180, 0.202, 0.180, 0.175, 0.180),
    (0.260, 0.120, 0.150, 0.240, 0.230, 0.100),
    (0.120, 0.300, 0.240, 0.090, 0.180, 0.200),
])
def test_static_equilibrium_matches_forward_kinetostatics(sliders_m: tuple[float, ...]) -> None:
    damped = FrictionParams(static_n=0.0, coulomb_n=0.0, viscous_n_s_per_m=6.0)
    plant = plant_with(slider=SliderParams(friction=LOCKED),
                       end_effector=EndEffectorParams(friction=damped),
                       initial_slider_positions_m=sliders_m, initial_ee_position_m=(0.02, -0.015))
    run(plant, 4.0, 1e-3)
    l1, l2 = split_sliders(sliders_m)
    true_x = model.forward_kinetostatics(plant.robot, l1, l2, (0.0, 0.0))
    assert np.linalg.norm(ee_m(plant) - true_x) < 1e-4
    # the true robot differs from nominal, which is why calibration matters
    nominal_x = model.forward_kinetostatics(model.CableRobotParams(), l1, l2, (0.0, 0.0))
    assert np.linalg.norm(nominal_x - true_x) > 1e-3


@pytest.mark.parametrize(("force_factor", "moves"), [(0.8, False), (1.5, True)])
def test_stiction_holds_a_small_force_and_slides_above_the_threshold(
        force_factor: float, moves: bool) -> None:
    static_n = EndEffectorParams().friction.static_n
    force = (0.6 * force_factor * static_n, -0.8 * force_factor * static_n)
    plant = plant_with(slider=SliderParams(friction=LOCKED),
                       disturbance=DisturbanceParams(constant_n=force, random_std_n=0.0))
    start = ee_m(plant)
    run(plant, 1.0, 2e-4)
    moved = ee_m(plant) - start
    if moves:
        assert np.linalg.norm(moved) > 5e-4
        assert np.dot(moved, force) > 0.0
    else:
        assert np.linalg.norm(moved) == 0.0


def test_clamp_holds_the_end_effector_and_release_frees_it() -> None:
    plant = plant_with()
    assert plant.operator_action("clamp_end_effector").startswith("end-effector clamped at")
    start = ee_m(plant)
    run(plant, 0.18, 2e-4, (0.02, 0.0, 0.0, 0.0, 0.0, 0.0))  # pull slider11 out: cable 1 tightens
    assert plant.truth()["slider_positions_mm"]["slider11"] > 220.0
    np.testing.assert_array_equal(ee_m(plant), start)
    assert plant.operator_action("release_end_effector") == "end-effector released"
    run(plant, 0.2, 2e-4)
    assert np.linalg.norm(ee_m(plant) - start) > 1e-3


def test_force_sensor_reads_the_true_tension_of_its_cable() -> None:
    plant = plant_with()
    noise_n = plant.params.force_sensor.noise_std_n
    assert plant.operator_action("mount_force_sensor:2") == "force sensor mounted in cable 2"
    readings = np.array([plant.read_sensor("cable_force_n") for _ in range(2000)])
    true_n = plant.truth()["tensions_n"][1]
    assert true_n > 1.0
    assert abs(readings.mean() - true_n) < 4.0 * noise_n / math.sqrt(readings.size)
    assert readings.std() == pytest.approx(noise_n, rel=0.1)
    plant.operator_action("unmount_force_sensor")
    unmounted = np.array([plant.read_sensor("cable_force_n") for _ in range(200)])
    assert abs(unmounted.mean()) < 5.0 * noise_n / math.sqrt(unmounted.size)
    with pytest.raises(ValueError, match="unknown operator action 'mount_force_sensor:4'"):
        plant.operator_action("mount_force_sensor:4")


def test_over_extension_raises_once_with_a_clear_message() -> None:
    plant = plant_with()
    plant.operator_action("clamp_end_effector")
    pull = (0.02, 0.0, 0.0, 0.0, 0.0, 0.0)
    with pytest.raises(PlantLimitError, match=r"^spring 1 over-extended: 10\d\.\d mm > 100 mm$"):
        run(plant, 1.0, 2e-4, pull)
    run(plant, 0.01, 2e-4, pull)  # still over the limit: reported only when it was crossed


def test_slack_cable_is_counted() -> None:
    taut = plant_with()
    assert taut.read_sensor("slack_cable_count") == 0.0
    slack = plant_with(initial_slider_positions_m=(0.211, 0.180, 0.202, 0.180, 0.040, 0.180),
                       initial_ee_position_m=(0.0, 0.0))
    assert slack.read_sensor("slack_cable_count") == 1.0


def _velocity_loop(plant: CablePlant, axis: int, speed_m_s: float, max_torque_nm: float,
                   seconds: float, dt_s: float) -> None:
    """Drive one axis at `speed_m_s` (m/s) with a saturated velocity loop (homing-like)."""
    rad_per_m = 2.0 * math.pi / plant.params.slider.screw_lead_m
    torques = [0.0] * 6
    for _ in range(round(seconds / dt_s)):
        error = speed_m_s * rad_per_m - plant.axis_velocity_rad_s(axis)
        torques[axis] = max(-max_torque_nm, min(max_torque_nm, 0.01 * error))
        plant.step(dt_s, torques)


def test_homing_against_a_hard_stop_settles_at_the_stop() -> None:
    plant = plant_with(initial_slider_positions_m=(0.211, 0.040, 0.202, 0.180, 0.175, 0.180))
    _velocity_loop(plant, 1, -0.010, 0.01, 1.5, 2e-4)
    low_m = plant.params.slider.hard_stops_m[0]
    position_m = plant.truth()["slider_positions_mm"]["slider12"] * 1e-3
    assert position_m == pytest.approx(low_m, abs=5e-5)
    assert plant.axis_position_rad(1) == pytest.approx(position_m * 2.0 * math.pi / 0.008)


def test_crash_into_a_hard_stop_faults_the_axis() -> None:
    plant = plant_with(initial_slider_positions_m=(0.211, 0.040, 0.202, 0.180, 0.175, 0.180))
    with pytest.raises(PlantLimitError, match=r"^slider12 driven into its hard stop at 2\d\.\d mm: "
                                              r"\d+ N > 200 N$") as raised:
        run(plant, 0.5, 2e-4, (0.0, -0.3, 0.0, 0.0, 0.0, 0.0))
    assert raised.value.axis == 1
    assert raised.value.emcy_code == 0x8A80  # EPOS4 negative limit switch error


def test_axes_are_the_six_sliders_in_node_order() -> None:
    plant = plant_with(slider=SliderParams(shaft_zero_m=(0.1,) * 6),
                       initial_slider_positions_m=(0.211, 0.180, 0.202, 0.180, 0.175, 0.180))
    assert AXES == ("slider11", "slider12", "slider21", "slider22", "slider31", "slider32")
    assert plant.axes == AXES
    assert plant.axis_position_rad(2) == pytest.approx((0.202 - 0.1) * 2.0 * math.pi / 0.008)
    run(plant, 0.05, 2e-4, (0.0, 0.0, 0.03, 0.0, 0.0, 0.0))
    moved = {a: mm for a, mm in plant.truth()["slider_positions_mm"].items()
             if abs(mm - 1e3 * plant.params.initial_slider_positions_m[AXES.index(a)]) > 1e-9}
    assert list(moved) == ["slider21"]
    assert plant.axis_velocity_rad_s(2) > 0.0


def _balanced_torques(plant: CablePlant) -> tuple[float, ...]:
    """Motor torques (N m) that cancel the initial cable load on every slider (from the model)."""
    l1, l2 = split_sliders(plant.params.initial_slider_positions_m)
    x = ee_m(plant)
    f = model.tensions(plant.robot, l1, l2, x)
    de_dl2 = model.slider_sensitivities(plant.robot, l1, l2, x).d_extension_d_l2
    lead_m_per_rad = plant.params.slider.screw_lead_m / (2.0 * math.pi)
    loads = np.ravel(np.column_stack([f, f * de_dl2]))  # axis order: i1, i2 per side
    return tuple(float(t) for t in loads * lead_m_per_rad)


HOLD_NM_PER_RAD = 3e-3  # proportional position hold of the test's "drives"


def _hold_torques(plant: CablePlant, balance_nm: tuple[float, ...],
                  start_rad: list[float]) -> list[float]:
    """Constant load balance plus a proportional hold about the start angle (N m)."""
    return [b - HOLD_NM_PER_RAD * (plant.axis_position_rad(a) - start_rad[a])
            for a, b in enumerate(balance_nm)]


def _conserved_energy_j(plant: CablePlant, balance_nm: tuple[float, ...],
                        start_rad: list[float]) -> float:
    """Mechanical energy plus the potential of the test's hold torques (J)."""
    moved = [plant.axis_position_rad(a) - start_rad[a] for a in range(6)]
    hold = sum(0.5 * HOLD_NM_PER_RAD * m * m - b * m for m, b in zip(moved, balance_nm,
                                                                        strict=True))
    return plant.mechanical_energy_j() + hold


@pytest.mark.parametrize(("dt_s", "seconds", "tolerance"), [(1e-4, 1.0, 1e-3), (1e-3, 8.0, 5e-3)])
def test_energy_is_conserved_without_friction(dt_s: float, seconds: float,
                                              tolerance: float) -> None:
    plant = plant_with(slider=SliderParams(friction=NO_FRICTION),
                       end_effector=EndEffectorParams(friction=NO_FRICTION),
                       initial_ee_position_m=(0.02, -0.01))
    balance = _balanced_torques(plant)
    start_rad = [plant.axis_position_rad(a) for a in range(6)]
    e0 = _conserved_energy_j(plant, balance, start_rad)
    energies, slider_speeds = [], []
    for _ in range(round(seconds / dt_s)):
        plant.step(dt_s, _hold_torques(plant, balance, start_rad))
        energies.append(_conserved_energy_j(plant, balance, start_rad))
        slider_speeds.append(abs(plant.axis_velocity_rad_s(1)))
    assert max(energies) < e0 * (1.0 + tolerance)  # no spurious gain
    assert min(energies) > e0 * (1.0 - tolerance)
    assert max(slider_speeds) > 1.0  # the sliders did exchange energy with the cables


def test_friction_only_removes_energy() -> None:
    plant = plant_with(initial_ee_position_m=(0.02, -0.01))
    e0 = plant.mechanical_energy_j()
    run(plant, 1.0, 2e-4)
    assert plant.mechanical_energy_j() < e0


def test_same_seed_same_run_other_seed_other_run() -> None:
    def history(seed: int) -> list[float]:
        plant = CablePlant(CablePlantParams(seed=seed))
        plant.operator_action("mount_force_sensor:1")
        out = []
        for _ in range(20):
            run(plant, 0.02, 2e-4)
            out += [*ee_m(plant), plant.read_sensor("cable_force_n")]
        return out

    assert history(7) == history(7)
    assert history(7) != history(8)


def test_truth_reports_true_parameters_and_stiffness() -> None:
    plant = plant_with()
    truth = plant.truth()
    json.dumps(truth)  # goes into results.json as it is
    assert truth["spring_rate_n_per_mm"] == pytest.approx([0.04738, 0.0539, 0.09152])
    assert truth["rest_length_mm"] == pytest.approx([702.0, 698.0, 688.0])
    l1, l2 = split_sliders(plant.params.initial_slider_positions_m)
    expected = model.stiffness_matrix(plant.robot, l1, l2, ee_m(plant)) * 1e-3
    np.testing.assert_allclose(truth["stiffness_matrix_n_per_mm"], expected)
    k = plant.true_stiffness_n_per_m(plant.params.initial_slider_positions_m)
    np.testing.assert_allclose(k, expected * 1e3, rtol=1e-6)
    assert np.all(np.linalg.eigvalsh(k) > 0.0)


def test_parameters_come_from_a_config_table() -> None:
    table = {"robot": {"spring_rate_n_per_m": [50.0, 50.0, 80.0]}, "tracker": {"rate_hz": 240},
             "initial_slider_positions_m": [0.2, 0.18, 0.2, 0.18, 0.2, 0.18], "seed": 3}
    params = CablePlantParams.model_validate(table)
    assert CablePlant(params).truth()["spring_rate_n_per_mm"] == pytest.approx([0.05, 0.05, 0.08])
    assert params.tracker.rate_hz == 240.0
    with pytest.raises(ValueError, match="between the hard stops"):
        CablePlantParams.model_validate({**table, "initial_slider_positions_m": [0.01] * 6})
    with pytest.raises(ValueError, match="spring_rate"):
        CablePlantParams.model_validate({"robot": {"spring_rate": [1, 2, 3]}})


def test_unknown_sensor_is_refused() -> None:
    with pytest.raises(KeyError, match="no sensor 'force_n'"):
        plant_with().read_sensor("force_n")


def test_a_broken_cable_is_reported_with_the_next_step_and_carries_no_tension() -> None:
    plant = plant_with()
    assert plant.truth()["tensions_n"][1] > 0.0
    plant.inject_fault("break_cable:2")
    with pytest.raises(PlantLimitError, match=r"^cable 2 broke$"):
        plant.step(2e-4, ZERO_TORQUE)
    run(plant, 0.01, 2e-4)  # reported once
    assert plant.truth()["tensions_n"][1] == 0.0
    with pytest.raises(ValueError, match="unknown fault 'break_cable:4'"):
        plant.inject_fault("break_cable:4")
