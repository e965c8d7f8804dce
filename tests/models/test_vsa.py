"""VSA-HD model: Willis statics, equilibria, paper approximations, limits and Table I."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from models import vsa

P = vsa.VsaParams()
SINH = vsa.VsaParams(spring1=vsa.SINH_SPRING, spring2=vsa.SINH_SPRING,
                     preset_max_rad=vsa.SINH_PRESET_MAX_RAD)
N = P.harmonic_ratio
TABLE_I = {"tau_max": 14.0, "sigma_max": 8000.0, "sigma_max_unloaded": 200.0,
           "stiffness_velocity": 450.0, "omega_max": 3.2}
"""Paper Table I (tau_M, sigma_M, sigma-bar_M, sigma-dot, omega)."""


def random_states(params: vsa.VsaParams, n: int, seed: int = 0):
    """n (th1, th2, tau_ext) within the rated presets and +/- 14 N m."""
    rng = np.random.default_rng(seed)
    top = params.preset_max_rad
    return (rng.uniform(-200.0, 200.0, n), rng.uniform(-top, top, n), rng.uniform(-14.0, 14.0, n))


@pytest.mark.parametrize("params", [P, SINH], ids=["four_bar", "sinh"])
def test_equilibrium_balances_the_load_on_every_node(params: vsa.VsaParams) -> None:
    th1, th2, tau = random_states(params, 500)
    eq = vsa.equilibrium(params, th1, th2, tau)
    np.testing.assert_allclose(vsa.load_torque(params, th1, th2, eq.link_rad), tau,
                               rtol=1e-9, atol=1e-9)
    rho = N / (N + 1.0)
    residual = (params.spring1.torque(eq.c_rad) + rho * params.spring2.torque(eq.f2_rad)
                - rho * tau)
    np.testing.assert_allclose(residual, 0.0, atol=1e-9)
    # Willis formula: the motor angles are what they were given
    np.testing.assert_allclose((N + 1) * eq.link_rad - N * eq.c_rad, th1, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose((N + 1) * eq.f2_rad - N * eq.c_rad, th2, rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("params", [P, SINH], ids=["four_bar", "sinh"])
def test_equilibrium_motor_torques_follow_from_virtual_work(params: vsa.VsaParams) -> None:
    th1, th2, tau = random_states(params, 50, seed=1)
    eq = vsa.equilibrium(params, th1, th2, tau)
    m1, m2 = eq.motor_torques_nm
    gear = params.stage_ratio
    # generalised forces on (q, c, f2) vanish: motors along a1, a2, load on q, springs on c, f2
    np.testing.assert_allclose((N + 1) * gear * m1 + tau, 0.0, atol=1e-9)
    np.testing.assert_allclose(-N * gear * (m1 + m2) - params.spring1.torque(eq.c_rad), 0.0,
                               atol=1e-9)
    np.testing.assert_allclose((N + 1) * gear * m2 - params.spring2.torque(eq.f2_rad), 0.0,
                               atol=1e-9)


@settings(max_examples=100, deadline=None)
@given(th1=st.floats(-200.0, 200.0), th2=st.floats(-149.0, 149.0), tau=st.floats(-12.0, 12.0))
def test_link_stiffness_is_the_derivative_of_the_load_torque(th1: float, th2: float,
                                                             tau: float) -> None:
    link = float(vsa.equilibrium(P, th1, th2, tau).link_rad)
    h = 1e-8
    slope = (vsa.load_torque(P, th1, th2, link + h) - vsa.load_torque(P, th1, th2, link - h)) / (
        2 * h)
    assert float(slope) == pytest.approx(float(vsa.link_stiffness(P, th1, th2, link)), rel=1e-5)


def test_unloaded_link_follows_eq19_to_order_one_over_n() -> None:
    th1, th2, _ = random_states(P, 200, seed=2)
    exact = vsa.unloaded_link_angle(P, th1, th2)
    approx = vsa.eq19_link_angle(P, th1, th2)
    # balanced springs c = -f2 would give q = (th1 - N th2 / (2N + 1)) / (N + 1); the factor
    # N / (N + 1) of the balance shifts that by a fraction of th2 / N^2
    balanced = (th1 - N * th2 / (2 * N + 1)) / (N + 1)
    assert np.all(np.abs(exact - balanced) <= 0.5 * np.abs(th2) / N**2)
    assert np.all(np.abs(exact - approx) <= 1.5 * (np.abs(th1) + np.abs(th2)) / N**2)


def test_link_stiffness_is_eq22_to_order_one_over_n() -> None:
    th1, th2, tau = random_states(P, 200, seed=3)
    eq = vsa.equilibrium(P, th1, th2, tau)
    eq22 = P.spring1.stiffness(eq.c_rad) + P.spring2.stiffness(eq.f2_rad)
    ratio = eq.stiffness_nm_per_rad / eq22
    assert np.all((ratio >= 1.0) & (ratio <= ((N + 1) / N) ** 2))


def test_motor1_compensation_holds_the_link_while_the_preset_changes() -> None:
    presets = np.linspace(-150.0, 150.0, 31)
    th1 = vsa.motor1_for_link(P, 0.3, presets)
    np.testing.assert_allclose(vsa.unloaded_link_angle(P, th1, presets), 0.3, atol=1e-12)
    # eq. 21 is the same to order 1/N: th1 = N q + th2 / 2 moves the link by ~ (q - th2/4N) / N
    drift = vsa.unloaded_link_angle(P, vsa.eq21_motor1(P, 0.3, presets), presets) - 0.3
    assert np.all(np.abs(drift) <= 1.5 * (0.3 + np.abs(presets) / (4 * N)) / N)


def test_preset_and_stiffness_maps_invert_each_other() -> None:
    presets = np.linspace(0.0, P.preset_max_rad, 16)
    sigma = vsa.stiffness_at(P, presets)
    assert np.all(np.diff(sigma) > 0.0)
    found = vsa.preset_for_stiffness(P, sigma)
    np.testing.assert_allclose(vsa.stiffness_at(P, found), sigma, rtol=1e-10)
    # sigma is flat at preset 0 (even in th2), so only the stiffness pins the preset down there
    np.testing.assert_allclose(found[1:], presets[1:], rtol=1e-9)


def test_no_preset_is_softer_than_preset_zero() -> None:
    with pytest.raises(ValueError, match=r"no preset is softer than 1\.8"):
        vsa.preset_for_stiffness(P, 1.0)


def test_symmetric_presets_and_loads_mirror_each_other() -> None:
    presets, loads = np.linspace(-150.0, 150.0, 7), np.linspace(-14.0, 14.0, 7)
    np.testing.assert_allclose(vsa.stiffness_at(P, presets, loads),
                               vsa.stiffness_at(P, -presets, -loads), rtol=1e-9)


def test_equilibrium_refuses_presets_beyond_the_spring_travel() -> None:
    with pytest.raises(ValueError, match="preset beyond the spring travel"):
        vsa.equilibrium(P, 0.0, 2.0 * (2 * N + 1) * P.spring1.travel_rad)
    with pytest.raises(ValueError, match="cannot carry"):
        vsa.equilibrium(SINH, 0.0, 0.0, 1e4)


@pytest.mark.parametrize("preset_rad", [0.0, 1.0])
def test_carried_is_where_the_equilibrium_exists(preset_rad) -> None:
    """Elementwise what the scalar equilibrium says: it solves where carried, raises where not
    (the sinh springs' torque is finite at the end of their travel)."""
    loads = np.linspace(-1e4, 1e4, 41)
    held = vsa.carried(SINH, preset_rad, loads)
    assert held.any() and not held.all()
    for load, ok in zip(loads, held, strict=True):
        if ok:
            vsa.equilibrium(SINH, 0.0, preset_rad, load)
        else:
            with pytest.raises(ValueError, match="cannot carry"):
                vsa.equilibrium(SINH, 0.0, preset_rad, load)


def test_max_link_torque_is_set_by_the_weaker_motor() -> None:
    gear = P.motor_to_link_ratio
    assert vsa.max_link_torque(P, P.preset_max_rad, 1) == pytest.approx(
        gear * P.motor1.max_torque_nm)
    weak = dataclasses.replace(P, motor2=dataclasses.replace(P.motor2, max_torque_nm=0.05))
    tau = vsa.max_link_torque(weak, P.preset_max_rad, 1)
    assert tau < gear * P.motor1.max_torque_nm
    held = vsa.equilibrium(weak, 0.0, P.preset_max_rad, tau).motor_torques_nm[1]
    assert float(held) == pytest.approx(0.05, rel=1e-6)


def test_motor_torque_respects_amplifier_and_voltage_limits() -> None:
    motor = dataclasses.replace(P.motor1, coulomb_friction_nm=0.0,
                                viscous_friction_nm_s_per_rad=0.0)
    w0, stall = motor.no_load_speed_rad_s, motor.stall_torque_nm
    assert vsa.motor_shaft_torque(motor, 1.0, 0.0) == motor.max_torque_nm
    assert vsa.motor_shaft_torque(motor, -1.0, 0.0) == -motor.max_torque_nm
    assert vsa.motor_shaft_torque(motor, 1.0, 0.99 * w0) == pytest.approx(0.01 * stall)
    assert vsa.motor_shaft_torque(motor, 0.0, 1.1 * w0) < 0.0, "driven past w0, it brakes"
    assert vsa.motor_shaft_torque(motor, 0.01, 100.0) == 0.01
    rubbing = P.motor1
    assert vsa.motor_shaft_torque(rubbing, 0.0, 50.0) < 0.0 < vsa.motor_shaft_torque(rubbing, 0.0,
                                                                                     -50.0)
    top = vsa.motor_top_speed(rubbing)
    assert vsa.motor_shaft_torque(rubbing, 1.0, top) == pytest.approx(0.0, abs=1e-9)


def test_preset_transfer_time_matches_constant_acceleration_without_load() -> None:
    """No preload to speak of, no friction, a stall torque far above the current limit."""
    spring = vsa.SinhSpring(1e-9, 10.0, 0.5)
    motor = vsa.MotorParams(rotor_inertia_kg_m2=1e-5, max_torque_nm=0.1, stall_torque_nm=100.0,
                            no_load_speed_rad_s=1e4)
    params = vsa.VsaParams(spring1=spring, spring2=spring, motor1=motor, motor2=motor,
                           preset_max_rad=20.0)
    alpha = motor.max_torque_nm / motor.rotor_inertia_kg_m2
    shaft = params.stage_ratio * 20.0
    expected = math.sqrt(2.0 * shaft / alpha)
    assert vsa.preset_transfer_time(params, 20.0, 0.0) == pytest.approx(expected, rel=1e-5)
    assert vsa.preset_transfer_time(params, -20.0, 0.0) == pytest.approx(expected, rel=1e-5)


def test_link_speed_is_motor1_top_speed_through_both_stages() -> None:
    still = dataclasses.replace(P, link_damping_nm_s_per_rad=0.0)
    assert vsa.link_speed_max(still) == pytest.approx(
        vsa.motor_top_speed(P.motor1) / (P.stage_ratio * (N + 1)))
    assert vsa.link_speed_max(P) < vsa.link_speed_max(still)


def test_gravity_pulls_the_bar_back_to_hanging() -> None:
    load = vsa.LinkLoad()
    moment = (0.108 * 0.1 + 5.0 * 0.2) * 9.81
    assert float(vsa.gravity_torque(load, math.pi / 2)) == pytest.approx(-moment)
    assert float(vsa.gravity_torque(load, -math.pi / 2, mass_hung=False)) == pytest.approx(
        0.108 * 0.1 * 9.81)


def test_nominal_design_reproduces_table_i() -> None:
    """Tolerance 10 % per the design brief; the nominal design lands within 1.5 %."""
    sheet = vsa.datasheet(P)
    for name, paper in TABLE_I.items():
        assert getattr(sheet, name) == pytest.approx(paper, rel=0.015), name
    assert sheet.sigma_max / sheet.sigma_max_unloaded == pytest.approx(40.0, rel=0.015)
    assert sheet.stiffness_velocity == pytest.approx(
        (sheet.sigma_max_unloaded - sheet.sigma_min_unloaded) / sheet.settling_time)
    assert set(sheet.figures()) == set(vsa.DATASHEET_UNITS)


def test_sinh_design_has_table_i_stiffness_but_millisecond_presets() -> None:
    sheet = vsa.datasheet(SINH)
    assert sheet.sigma_max_unloaded == pytest.approx(200.0, rel=0.01)
    assert sheet.sigma_max == pytest.approx(8000.0, rel=0.02)
    assert sheet.settling_time < 0.05, "milliradian preset travel: far faster than Table I"


def test_solve_increasing_finds_roots_elementwise() -> None:
    targets = np.linspace(-5.0, 5.0, 11)

    def cubic(x: np.ndarray, where: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return x**3 + x - targets[where], 3 * x**2 + 1

    root = vsa.solve_increasing(cubic, np.full(11, -10.0), np.full(11, 10.0))
    np.testing.assert_allclose(root**3 + root, targets, atol=1e-12)


def test_a_motors_torque_law_is_its_shaft_torque_everywhere() -> None:
    """The plant's bound law: motor_shaft_torque's clipping and friction, to the bit."""
    rng = np.random.default_rng(3)
    for motor in (P.motor1, P.motor2):
        law = vsa.motor_torque_law(motor)
        commands = rng.uniform(-3.0, 3.0, 500) * motor.max_torque_nm
        speeds = rng.uniform(-1.5, 1.5, 500) * motor.no_load_speed_rad_s
        for command, speed in zip(commands.tolist(), speeds.tolist(), strict=True):
            line = motor.stall_torque_nm * speed / motor.no_load_speed_rad_s
            clipped = min(max(command, max(-motor.max_torque_nm, -motor.stall_torque_nm - line)),
                          min(motor.max_torque_nm, motor.stall_torque_nm - line))
            friction = (motor.coulomb_friction_nm * speed
                        / (abs(speed) + motor.friction_speed_rad_s)
                        + motor.viscous_friction_nm_s_per_rad * speed)
            assert law(command, speed) == clipped - friction
