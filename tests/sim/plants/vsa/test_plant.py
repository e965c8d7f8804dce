"""Simulated VSA-HD: passivity, statics against the model, fixtures, limits, sensors, truth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from models import vsa
from sim.plant import PlantLimitError
from sim.plants.vsa.params import VsaPlantParams
from sim.plants.vsa.plant import VsaPlant
from sim.plants.vsa.spring_table import SpringTable

DT = 1e-4  # 1 kHz cycle in 10 substeps
TABLE_I = {"tau_max": 14.0, "sigma_max": 8000.0, "sigma_max_unloaded": 200.0,
           "stiffness_velocity": 450.0, "omega_max": 3.2}
"""Paper Table I (tau_M, sigma_M, sigma-bar_M, sigma-dot, omega)."""
FRICTIONLESS = {"coulomb_friction_nm": 0.0, "viscous_friction_nm_s_per_rad": 0.0}


def plant_with(**sections: object) -> VsaPlant:
    """A plant from a partial [plant] table, as `--set` would give."""
    return VsaPlant(VsaPlantParams.model_validate(sections))


def place_at_preset(plant: VsaPlant, preset_rad: float, link_rad: float = 0.0) -> None:
    """Put the plant at rest at its unloaded equilibrium, motor 1 holding `link_rad`."""
    th1 = float(vsa.motor1_for_link(plant.model, link_rad, preset_rad))
    eq = vsa.equilibrium(plant.model, th1, preset_rad)
    plant.set_state((float(eq.link_rad), float(eq.c_rad), float(eq.f2_rad)))


def servo(plant: VsaPlant, axis: int, target_rad: float) -> float:
    """A stiff PD on a motor shaft (N m), standing in for a drive in position control."""
    return 5.0 * (target_rad - plant.axis_position_rad(axis)) - 0.02 * plant.axis_velocity_rad_s(
        axis)


@pytest.mark.parametrize("mass, state", [
    ("hang_mass", ((0.2, -0.3, 0.35), (0.5, 0.0, -0.05))),       # soft springs, pendulum
    ("unhang_mass", ((0.2, -0.3, 0.35), (0.5, 0.0, -0.05))),
    ("unhang_mass", ((0.0, -0.755, 0.74), (0.0, 0.3, -0.3))),  # near the rated preset: stiff
])
def test_free_plant_is_passive(mass: str, state: tuple) -> None:
    plant = plant_with(motor1=FRICTIONLESS, motor2=FRICTIONLESS, link_damping_nm_s_per_rad=0.0)
    plant.operator_action(mass)
    plant.set_state(*state)
    start = plant.mechanical_energy_j()
    worst = 0.0
    for i in range(100_000):  # 10 s
        plant.step(DT, (0.0, 0.0))
        if i % 1000 == 999:
            worst = max(worst, abs(plant.mechanical_energy_j() - start))
    assert worst < 1e-3 * start
    assert plant.time_s == pytest.approx(10.0)


def test_motor_axes_follow_the_willis_formula() -> None:
    plant = VsaPlant()
    plant.set_state((0.1, -0.2, 0.3), (1.0, 2.0, -3.0))
    n, g = 100.0, 1.6
    assert plant.axis_position_rad(0) == pytest.approx(g * ((n + 1) * 0.1 + n * 0.2))
    assert plant.axis_position_rad(1) == pytest.approx(g * ((n + 1) * 0.3 + n * 0.2))
    assert plant.axis_velocity_rad_s(0) == pytest.approx(g * ((n + 1) * 1.0 - n * 2.0))
    assert plant.axis_velocity_rad_s(1) == pytest.approx(g * ((n + 1) * -3.0 - n * 2.0))


def test_model_holding_torques_keep_the_plant_at_rest() -> None:
    """Statics of plant and model agree: the model's motor torques hold a loaded equilibrium."""
    plant = VsaPlant()
    model, load = plant.model, plant.load
    th1, th2 = 30.0, 120.0
    link = 0.5  # solve q = q_eq(th1, th2, gravity(q)) by fixed point
    for _ in range(50):
        eq = vsa.equilibrium(model, th1, th2, vsa.gravity_torque(load, link))
        link = float(eq.link_rad)
    plant.set_state((link, float(eq.c_rad), float(eq.f2_rad)))
    torques = tuple(float(t) for t in eq.motor_torques_nm)
    for _ in range(5000):
        plant.step(DT, torques)
    (q, c, f2), velocities = plant.state
    assert (q, c, f2) == pytest.approx((link, float(eq.c_rad), float(eq.f2_rad)), abs=1e-9)
    assert max(abs(v) for v in velocities) < 1e-6


def test_clamp_reads_the_maximum_torque_and_holds_the_link() -> None:
    plant = VsaPlant()
    preset = plant.model.preset_max_rad
    place_at_preset(plant, preset)
    assert plant.operator_action("clamp_output") == "output clamped at +0.0000 rad"
    g, full = plant.model.stage_ratio, plant.model.motor1.max_torque_nm
    for i in range(20_000):  # ramp motor 1 to full activation over 1 s, then hold
        plant.step(DT, (full * min(1.0, i / 10_000), servo(plant, 1, g * preset)))
    truth = plant.truth()
    assert plant.clamp_torque_nm() == pytest.approx(truth["tau_max"], rel=1e-3)
    reading = plant.read_sensor("link_torque_nm")
    assert reading == pytest.approx(truth["tau_max"], abs=0.03)
    assert round(reading / 1e-3) * 1e-3 == pytest.approx(reading, abs=1e-12)
    assert plant.state[0][0] == 0.0
    th1, th2 = plant.axis_position_rad(0) / g, plant.axis_position_rad(1) / g
    assert float(vsa.load_torque(plant.model, th1, th2, 0.0)) == pytest.approx(
        -plant.clamp_torque_nm(), rel=1e-4)
    # sigma_max is the larger of the two directions' plateau stiffnesses; this ramp loads
    # the link negatively, so its plateau is that direction's maximum torque
    limit = plant.params.spring_torque_limit_nm
    negative_max = vsa.max_link_torque(plant.model, preset, -1, limit)
    plateau_stiffness = float(vsa.link_stiffness(plant.model, th1, th2, 0.0))
    assert plateau_stiffness == pytest.approx(
        float(vsa.stiffness_at(plant.model, preset, -negative_max)), rel=0.01)
    assert plateau_stiffness <= truth["sigma_max"] * 1.001
    assert plant.operator_action("release_output") == "output released at +0.0000 rad"
    assert abs(plant.read_sensor("link_torque_nm")) < 0.03


def test_preset_transfer_in_the_plant_takes_the_true_settling_time() -> None:
    plant = VsaPlant()
    model, g = plant.model, plant.model.stage_ratio
    place_at_preset(plant, model.preset_max_rad)
    presets = np.linspace(-1.0, model.preset_max_rad + 1.0, 2000)
    motor1 = g * vsa.motor1_for_link(model, 0.0, presets)
    while plant.axis_position_rad(1) > 0.0:
        target = float(np.interp(plant.axis_position_rad(1) / g, presets, motor1))
        plant.step(DT, (servo(plant, 0, target), -1.0))
    assert plant.time_s == pytest.approx(plant.truth()["settling_time"], rel=1e-3)
    assert abs(plant.state[0][0]) < 0.01, "motor 1 held the link"


def test_no_load_speed_is_the_true_speed_limit() -> None:
    plant = plant_with(link={"test_mass_hung": False})
    preset = plant.model.preset_max_rad
    place_at_preset(plant, preset, link_rad=-1.9)
    g = plant.model.stage_ratio
    speeds = []
    for i in range(8000):
        plant.step(DT, (1.0, servo(plant, 1, g * preset)))
        if i >= 4000:
            speeds.append(plant.state[1][0])
    assert float(np.mean(speeds)) == pytest.approx(plant.truth()["omega_max"], rel=2e-3)


def test_hard_stop_raises_on_each_strike_and_holds_the_link() -> None:
    plant = plant_with(link={"test_mass_hung": False})
    preset = plant.model.preset_max_rad
    hold = plant.model.stage_ratio * preset
    place_at_preset(plant, preset, link_rad=1.99)
    push = 0.2 * plant.model.motor1.max_torque_nm
    strikes = []
    for _ in range(15_000):  # the springs ring after the impact: it may bounce, then rests
        try:
            plant.step(DT, (push, servo(plant, 1, hold)))
        except PlantLimitError as error:
            strikes.append((plant.time_s, str(error)))
    assert strikes[0][1] == "link hit its hard stop at +2.000 rad (stops at +/-2.000 rad)"
    assert strikes[-1][0] < 0.5
    assert plant.state[0][0] == 2.0
    for _ in range(3000):  # pulling back: the stop lets go
        plant.step(DT, (-push, servo(plant, 1, hold)))
    assert plant.state[0][0] < 1.99


def test_spring_beyond_its_rating_raises() -> None:
    plant = plant_with(spring_torque_limit_nm=5.0)
    plant.operator_action("clamp_output")
    full = plant.model.motor1.max_torque_nm
    with pytest.raises(PlantLimitError, match=r"^spring S1 over-extended at -0\.\d{4} rad "
                                              r"\(torque above its 5 N m rating\)$"):
        for i in range(20_000):
            plant.step(DT, (full * min(1.0, i / 10_000), servo(plant, 1, 0.0)))


def test_output_encoder_quantises_behind_its_gear() -> None:
    plant = VsaPlant()
    step = 2 * math.pi / (2000 * 100)
    assert plant.truth()["output_encoder_rad_per_count"] == pytest.approx(step)
    for link in (0.0, 0.4 * step, 0.6 * step, -1.7e-3, 1.23456):
        plant.set_state((link, 0.0, 0.0))
        counts = plant.read_sensor("output_encoder_counts")
        assert counts == round(link / step)
        assert plant.read_sensor("output_angle_rad") == pytest.approx(counts * step, abs=1e-15)
    assert round(1.8e-3 / step) == 57, "a deflection of 1.8 mrad is 57 counts"


def test_sensor_noise_is_seeded() -> None:
    def readings(seed: int) -> list[float]:
        plant = plant_with(seed=seed, output_encoder={"noise_std_counts": 2.0})
        plant.set_state((0.01, 0.0, 0.0))
        plant.operator_action("clamp_output")
        return [plant.read_sensor(name) for name in ("output_encoder_counts",
                                                     "link_torque_nm") for _ in range(20)]

    assert readings(3) == readings(3)
    assert readings(3) != readings(4)
    assert len(set(readings(3)[:20])) > 1, "the jitter moves the count"


def test_test_mass_changes_gravity_and_inertia() -> None:
    plant = VsaPlant()
    hung = plant.link_inertia_kg_m2()
    assert plant.operator_action("unhang_mass") == "5 kg test mass taken off the bar"
    assert hung - plant.link_inertia_kg_m2() == pytest.approx(5.0 * 0.2**2)
    assert plant.truth()["gravity_moment_nm"] == pytest.approx(0.108 * 0.1 * 9.81)
    assert plant.operator_action("hang_mass") == "5 kg test mass hung on the bar"
    with pytest.raises(ValueError, match="unknown operator action 'tare'"):
        plant.operator_action("tare")
    with pytest.raises(KeyError, match="no sensor 'force_n'"):
        plant.read_sensor("force_n")


def test_default_truth_reproduces_table_i() -> None:
    truth = VsaPlant().truth()
    for name, paper in TABLE_I.items():
        assert truth[name] == pytest.approx(paper, rel=0.10), name
    assert truth["spring"] == {"torsion_rate_nm_per_rad": 0.2045, "crank_ratio": 0.7,
                               "rocker_ratio": 0.1967}
    assert set(vsa.DATASHEET_UNITS) <= set(truth)


def test_truth_follows_parameter_changes() -> None:
    stiffer = plant_with(four_bar={"torsion_rate_nm_per_rad": 0.25})
    base = VsaPlant()
    assert stiffer.truth()["sigma_max_unloaded"] == pytest.approx(
        base.truth()["sigma_max_unloaded"] * 0.25 / 0.2045, rel=1e-6)
    sinh = plant_with(spring_kind="sinh")
    assert sinh.truth()["spring"] == {"torque_scale_nm": 0.0175, "rate_per_rad": 571.0,
                                      "max_deflection_rad": 0.02}
    assert sinh.true_stiffness_nm_per_rad(0.0) == pytest.approx(
        2.0 * 0.0175 * 571.0 * (1 + (101 / 100) ** 2) / 2, rel=1e-9)


def test_the_truth_keeps_the_springs_rating_where_the_motors_could_give_more() -> None:
    # at the largest harmonic ratio the plant takes (1e9 is refused, issue 11 item 4) motor 1
    # alone would hold 0.0866 N m x 1.6 x 501 = 69 N m, beyond what the springs carry rated
    plant = plant_with(harmonic_ratio=500.0)
    model, rating = plant.model, plant.params.spring_torque_limit_nm
    truth = plant.truth()
    assert truth["tau_max"] < 0.9 * vsa.max_link_torque(model, model.preset_max_rad)
    spring_torques = []
    for sign in (1, -1):
        eq = vsa.equilibrium(model, 0.0, model.preset_max_rad, sign * truth["tau_max"])
        spring_torques.append(max(abs(float(model.spring1.torque(eq.c_rad))),
                                  abs(float(model.spring2.torque(eq.f2_rad)))))
    assert max(spring_torques) == pytest.approx(rating, rel=1e-6)


def test_partial_motor_table_keeps_that_motors_defaults() -> None:
    params = VsaPlantParams.model_validate({"motor2": {"max_torque_nm": 0.2}})
    assert params.motor2.max_torque_nm == 0.2
    assert params.motor2.no_load_speed_rad_s == vsa.MOTOR2.no_load_speed_rad_s
    assert params.motor1.max_torque_nm == vsa.MOTOR1.max_torque_nm


@pytest.mark.parametrize("table, problem", [
    ({"motor2": {"bogus": 1.0}}, "Extra inputs are not permitted"),
    ({"four_bar": {"rocker_ratio": 0.8}}, "four-bar needs"),
    ({"four_bar": {"preset_max_rad": 160.0}}, "preset beyond the spring travel"),
    ({"motor2": {"max_torque_nm": 0.01}}, "motor 2 cannot hold the rated preset"),
    ({"harmonic_ratio": 1e9}, "less than or equal to 500"),
])
def test_parameters_are_validated(table: dict, problem: str) -> None:
    with pytest.raises(ValueError, match=problem):
        VsaPlantParams.model_validate(table)


@pytest.mark.parametrize("spring", [vsa.FOUR_BAR_SPRING, vsa.SINH_SPRING], ids=["four_bar", "sinh"])
def test_spring_table_matches_the_model(spring) -> None:
    table = SpringTable(spring, 40.0)
    q = np.linspace(table.low_rad, table.high_rad, 3001)
    looked_up = np.array([table.torque(x) for x in q])
    np.testing.assert_allclose(looked_up, spring.torque(q), atol=1e-6)
    assert float(spring.torque(table.high_rad)) == pytest.approx(40.0)
    beyond = table.torque(table.high_rad + 1e-4)
    assert beyond == pytest.approx(40.0 + 1e-4 * float(spring.stiffness(table.high_rad)))


def test_a_broken_spring_is_reported_with_the_next_step_and_carries_no_torque() -> None:
    plant = VsaPlant()
    place_at_preset(plant, plant.model.preset_max_rad)
    plant.inject_fault("break_spring:1")
    with pytest.raises(PlantLimitError, match=r"^spring S1 broke$"):
        plant.step(DT, (0.0, 0.0))
    plant.step(DT, (0.0, 0.0))  # reported once
    with pytest.raises(ValueError, match="unknown fault 'break_spring:3'"):
        plant.inject_fault("break_spring:3")


def _cycles(plant: VsaPlant, cycles: int, push_nm: float, hold_rad: float, *,
            whole_cycles: bool) -> list[tuple[float, str]]:
    """`cycles` 1 ms cycles of 10 substeps, motor 1 pushing with a torque rising over each
    cycle, motor 2 servoed to `hold_rad` once a cycle: as one `advance` per cycle or one
    `step` per substep. Returns the plant limits raised, with the time."""
    events = []
    for _ in range(cycles):
        series = ([push_nm * (0.5 + 0.05 * k) for k in range(10)],
                  [servo(plant, 1, hold_rad)] * 10)
        try:
            if whole_cycles:
                plant.advance(DT, series)
            else:
                for command1, command2 in zip(*series, strict=True):
                    plant.step(DT, (command1, command2))
        except PlantLimitError as error:
            events.append((plant.time_s, str(error)))
    return events


@pytest.mark.parametrize("case", ["stop-strike-and-release", "spring-over-rating",
                                  "broken-spring", "pendulum"])
def test_a_whole_cycle_in_one_call_is_the_same_as_substep_by_substep(case: str) -> None:
    """`advance` keeps the state in locals across substeps: the same arithmetic, the same
    limits at the same substep, the same state after them, as `step` once per substep."""
    plants = []
    for whole_cycles in (False, True):
        plant = plant_with(spring_torque_limit_nm=5.0) if case == "spring-over-rating" \
            else plant_with(link={"test_mass_hung": case == "pendulum"})
        preset = plant.model.preset_max_rad
        hold = plant.model.stage_ratio * preset
        full = plant.model.motor1.max_torque_nm
        if case == "stop-strike-and-release":
            place_at_preset(plant, preset, link_rad=1.99)
            events = _cycles(plant, 800, 0.2 * full, hold, whole_cycles=whole_cycles)
            events += _cycles(plant, 300, -0.2 * full, hold, whole_cycles=whole_cycles)
        elif case == "spring-over-rating":
            plant.operator_action("clamp_output")
            events = _cycles(plant, 2000, full, 0.0, whole_cycles=whole_cycles)
        elif case == "broken-spring":
            place_at_preset(plant, preset)
            events = _cycles(plant, 5, 0.0, hold, whole_cycles=whole_cycles)
            plant.inject_fault("break_spring:2")
            events += _cycles(plant, 200, 0.0, hold, whole_cycles=whole_cycles)
        else:
            plant.set_state((0.2, -0.3, 0.35), (0.5, 0.0, -0.05))
            events = _cycles(plant, 1000, 0.0, 0.0, whole_cycles=whole_cycles)
        plants.append((plant.state, plant.time_s, plant.clamp_torque_nm(),
                       plant.read_sensor("output_encoder_counts"), events))
    assert plants[0] == plants[1]
    events = plants[0][4]
    expected = {"stop-strike-and-release": "link hit its hard stop",
                "spring-over-rating": "spring S1 over-extended", "broken-spring": "spring S2 broke",
                "pendulum": None}[case]
    assert (expected is None) == (not events)
    assert expected is None or events[0][1].startswith(expected)
