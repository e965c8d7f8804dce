"""Willis-formula model of the VSA-HD (DESIGN section 5, paper Sec. IV): statics and limits.

Angles are the paper's: th1, th2 are the motor angles after the first 1.6:1 stage (paper q1,
q2), c the joined circular splines, q the link (HD1's dynamic spline), f2 HD2's dynamic spline.
With the harmonic-drive ratio N the Willis formula (eqs. 15, 16) reads

    th1 = (N + 1) q - N c,        th2 = (N + 1) f2 - N c,

spring S1 ties c to the frame and S2 ties f2 to the frame. With the motors held and a load
torque tau_ext on the link (positive along q; the actuator's output torque is -tau_ext), the
energy E1(c) + E2(f2) - tau_ext q is stationary where

    tau_s1(c) + N / (N + 1) tau_s2(f2) = N / (N + 1) tau_ext,

equivalently tau_ext = (N + 1) / N tau_s1(c) + tau_s2(f2) at c = ((N + 1) q - th1) / N, and
the link stiffness is ((N + 1) / N)^2 sigma_s1(c) + sigma_s2(f2) (~ sigma_S1 + sigma_S2,
eq. 22). After the first stage motor 1 holds -tau_ext / (N + 1) and motor 2 tau_s2(f2) /
(N + 1). Unloaded, the springs balance at c ~ -f2 ~ -th2 / (2 N + 1), so the link sits at
q ~ (th1 - th2 / 2) / N (eq. 19): motor 1 moves the link, motor 2 sets the preload, and a
preload change needs th1 = th2 / 2 + N q to hold the link (eq. 21).

The stiffness preset is th2 (rad, after the first stage); `preset_max_rad` is the rated
maximum-stiffness preset where the datasheet figures are taken. Every function takes the
parameters it needs, so analysis runs them with nominal or fitted parameters and the simulated
plant with the true ones. Elementwise on numpy arrays unless the docstring says scalar.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from models.arrays import Array, BoolArray, IntArray
from models.springs import FourBarSpring, SinhSpring, SpringElement


@dataclass(frozen=True)
class MotorParams:
    """One prime mover referred to its shaft (SI).

    Torque is limited by the amplifier (`max_torque_nm`) and by the supply voltage: between
    -stall (1 + w / w0) and stall (1 - w / w0). Friction of the bearings, the first stage and
    the wave generator acts at the motor shaft: tau_c w / (|w| + w_s) + b w.
    """

    rotor_inertia_kg_m2: float
    max_torque_nm: float
    stall_torque_nm: float
    no_load_speed_rad_s: float
    coulomb_friction_nm: float = 0.0
    viscous_friction_nm_s_per_rad: float = 0.0
    friction_speed_rad_s: float = 1.0

    def __post_init__(self) -> None:
        if min(self.rotor_inertia_kg_m2, self.max_torque_nm, self.stall_torque_nm,
               self.no_load_speed_rad_s, self.friction_speed_rad_s) <= 0.0:
            raise ValueError(f"motor inertia, torques, speeds must be positive, got {self}")
        if min(self.coulomb_friction_nm, self.viscous_friction_nm_s_per_rad) < 0.0:
            raise ValueError(f"motor friction must not be negative, got {self}")


FOUR_BAR_SPRING = FourBarSpring(torsion_rate_nm_per_rad=0.2045, crank_ratio=0.7,
                                rocker_ratio=0.1967)
"""Nominal four-bar: ground 20 mm, crank 14 mm, rocker 3.934 mm (coupler 9.934 mm), k 0.2045.

Its toggle is at 0.766 rad; the rated preset (th2 = 150 rad, springs preloaded to 0.746 rad)
sits where sigma grows like tau^3, which gives sigma_M / sigma-bar_M = 40 at 14 N m (Table I).
"""

SINH_SPRING = SinhSpring(torque_scale_nm=0.0175, rate_per_rad=571.0, max_deflection_rad=0.02)
"""Generic element at Table I's stiffness figures: b = sqrt(8000^2 - 200^2) / 14 N m, a b = 10."""

SINH_PRESET_MAX_RAD = 1.05
"""Rated preset of the sinh element (rad): springs preloaded to about 5 mrad."""

MOTOR1 = MotorParams(rotor_inertia_kg_m2=1.2e-5, max_torque_nm=0.086634, stall_torque_nm=0.82,
                     no_load_speed_rad_s=525.0, coulomb_friction_nm=2.0e-3,
                     viscous_friction_nm_s_per_rad=2.0e-6)
"""Motor 1 (link), EC 45 flat class: 0.086634 N m x 1.6 x 101 = 14 N m, 525 rad/s -> 3.2 rad/s."""

MOTOR2 = MotorParams(rotor_inertia_kg_m2=1.2e-5, max_torque_nm=0.12, stall_torque_nm=0.82,
                     no_load_speed_rad_s=580.0, coulomb_friction_nm=2.0e-3,
                     viscous_friction_nm_s_per_rad=2.0e-6)
"""Motor 2 (preset): outlasts the preload tau_s2 / (1.6 x 101) at tau_M; its speed sets T_sigma."""


@dataclass(frozen=True)
class VsaParams:
    """The actuator: springs S1 (c) and S2 (f2), motors, gear ratios, rated preset range."""

    spring1: SpringElement = FOUR_BAR_SPRING
    spring2: SpringElement = FOUR_BAR_SPRING
    motor1: MotorParams = MOTOR1
    motor2: MotorParams = MOTOR2
    harmonic_ratio: float = 100.0
    stage_ratio: float = 1.6
    preset_max_rad: float = 150.0
    link_damping_nm_s_per_rad: float = 0.5
    """Viscous damping of the output (bearings, seals, spring hysteresis)."""

    def __post_init__(self) -> None:
        if self.harmonic_ratio < 2.0 or self.stage_ratio <= 0.0 or self.preset_max_rad <= 0.0:
            raise ValueError(f"need N >= 2, a positive stage ratio and preset range, got "
                             f"{self.harmonic_ratio}, {self.stage_ratio}, {self.preset_max_rad}")
        if self.link_damping_nm_s_per_rad < 0.0:
            raise ValueError(f"link damping must not be negative, got "
                             f"{self.link_damping_nm_s_per_rad}")

    @property
    def motor_to_link_ratio(self) -> float:
        """Motor-1 shaft turns per link turn with the springs still: stage x (N + 1)."""
        return self.stage_ratio * (self.harmonic_ratio + 1.0)


@dataclass(frozen=True)
class LinkLoad:
    """The test load: a bar hanging down at q = 0 and a test mass at `mass_arm_m`."""

    bar_mass_kg: float = 0.108
    bar_length_m: float = 0.200
    test_mass_kg: float = 5.0
    mass_arm_m: float = 0.200
    gravity_m_s2: float = 9.81

    def gravity_moment_nm(self, mass_hung: bool = True) -> float:
        """m g r of bar (about its centre) and, when hung, test mass (N m)."""
        moment = self.bar_mass_kg * 0.5 * self.bar_length_m
        if mass_hung:
            moment += self.test_mass_kg * self.mass_arm_m
        return moment * self.gravity_m_s2

    def inertia_kg_m2(self, hub_inertia_kg_m2: float, mass_hung: bool = True) -> float:
        """Link inertia (kg m^2): hub, bar about its end and, when hung, the test mass as a
        point at its arm."""
        inertia = hub_inertia_kg_m2 + self.bar_mass_kg * self.bar_length_m**2 / 3.0
        if mass_hung:
            inertia += self.test_mass_kg * self.mass_arm_m**2
        return inertia


def gravity_torque(load: LinkLoad, link_rad: ArrayLike, mass_hung: bool = True) -> Array:
    """Load torque of gravity on the link (N m) at the link angle (rad, 0 = hanging down)."""
    return -load.gravity_moment_nm(mass_hung) * np.sin(np.asarray(link_rad, dtype=float))


# --- kinematics and statics --------------------------------------------------------------


def node_angles(p: VsaParams, th1: ArrayLike, th2: ArrayLike,
                link_rad: ArrayLike) -> tuple[Array, Array]:
    """Spring angles (c, f2) (rad) from the motor angles and the link angle (rad)."""
    n = p.harmonic_ratio
    c = ((n + 1.0) * np.asarray(link_rad, dtype=float) - np.asarray(th1, dtype=float)) / n
    return c, (np.asarray(th2, dtype=float) + n * c) / (n + 1.0)


def load_torque(p: VsaParams, th1: ArrayLike, th2: ArrayLike, link_rad: ArrayLike) -> Array:
    """Load torque on the link (N m) that holds it at `link_rad` with the motors held.

    The actuator's output torque is its negative (what a torque sensor in a clamp reads).
    """
    c, f2 = node_angles(p, th1, th2, link_rad)
    n = p.harmonic_ratio
    return (n + 1.0) / n * p.spring1.torque(c) + p.spring2.torque(f2)


def link_stiffness(p: VsaParams, th1: ArrayLike, th2: ArrayLike, link_rad: ArrayLike) -> Array:
    """Link stiffness d(load_torque)/d(link angle) (N m/rad)."""
    return node_stiffness(p, *node_angles(p, th1, th2, link_rad))


def node_stiffness(p: VsaParams, c: ArrayLike, f2: ArrayLike) -> Array:
    """Link stiffness (N m/rad) with the springs at c, f2 (rad): ((N+1)/N)^2 s1 + s2."""
    n = p.harmonic_ratio
    return ((n + 1.0) / n) ** 2 * p.spring1.stiffness(c) + p.spring2.stiffness(f2)


@dataclass(frozen=True)
class Equilibrium:
    """Static equilibrium with the motors held: angles (rad), stiffness, motor torques."""

    link_rad: Array
    c_rad: Array
    f2_rad: Array
    stiffness_nm_per_rad: Array
    motor_torques_nm: tuple[Array, Array]
    """Torques the motor shafts exert to hold (N m), motor 1 and motor 2."""


Residual = Callable[[Array, IntArray], tuple[Array, Array]]
"""f(x, where): the (value, slope) of an elementwise function at x, for the elements `where`
(flat indices) of the problem it belongs to."""


def _spring_bracket(p: VsaParams, th2: Array, tau: Array) -> tuple[Array, Array, Residual]:
    """The range (lo, hi) of the spring-1 angle c (rad) inside both springs' travel at preset
    th2 (rad), and the equilibrium residual in c (N m) with its slope under the link torque
    `tau` (N m), for flat element indices. Raises ValueError when the preset itself is
    beyond the travel."""
    n = p.harmonic_ratio
    rho = n / (n + 1.0)
    t1, t2 = p.spring1.travel_rad, p.spring2.travel_rad
    lo = np.maximum(-t1, (-(n + 1.0) * t2 - th2) / n)
    hi = np.minimum(t1, ((n + 1.0) * t2 - th2) / n)
    if np.any(lo >= hi):
        raise ValueError(f"preset beyond the spring travel: th2 up to {np.max(np.abs(th2))} rad")
    flat_th2, flat_tau = th2.ravel(), tau.ravel()

    def residual(c: Array, where: IntArray) -> tuple[Array, Array]:
        f2 = (flat_th2[where] + n * c) / (n + 1.0)
        torque1, stiffness1 = p.spring1.torque_and_stiffness(c)
        torque2, stiffness2 = p.spring2.torque_and_stiffness(f2)
        return torque1 + rho * (torque2 - flat_tau[where]), stiffness1 + rho * rho * stiffness2

    return lo, hi, residual


def _at(f: Residual, x: Array) -> Array:
    """f's values at x, all elements."""
    return f(x.ravel(), np.arange(x.size))[0].reshape(x.shape)


def carried(p: VsaParams, th2: ArrayLike, tau_ext: ArrayLike) -> BoolArray:
    """Where the springs carry the link torque `tau_ext` (N m) at preset th2 (rad) within
    their travel (elementwise). Raises ValueError when the preset is beyond the travel."""
    th2, tau = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (th2, tau_ext)))
    lo, hi, residual = _spring_bracket(p, th2, tau)
    return (_at(residual, lo) <= 0.0) & (_at(residual, hi) >= 0.0)


def equilibrium(p: VsaParams, th1: ArrayLike, th2: ArrayLike,
                tau_ext: ArrayLike = 0.0) -> Equilibrium:
    """Equilibrium of the link under the external torque `tau_ext` (N m) at th1, th2 (rad).

    Raises ValueError when the springs cannot carry the load within their travel.
    """
    n = p.harmonic_ratio
    th1, th2, tau = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (th1, th2,
                                                                             tau_ext)))
    lo, hi, residual = _spring_bracket(p, th2, tau)
    if np.any(_at(residual, lo) > 0.0) or np.any(_at(residual, hi) < 0.0):
        raise ValueError(f"springs cannot carry {np.max(np.abs(tau)):.4g} N m within travel")
    c = solve_increasing(residual, lo, hi)
    f2 = (th2 + n * c) / (n + 1.0)
    link = (th1 + n * c) / (n + 1.0)
    gear = p.motor_to_link_ratio
    return Equilibrium(link, c, f2, node_stiffness(p, c, f2),
                       (-tau / gear, p.spring2.torque(f2) / gear))


def solve_increasing(f: Residual, lo: Array, hi: Array, tol: float = 1e-14,
                     iterations: int = 200) -> Array:
    """Root of increasing f in [lo, hi] elementwise: Newton steps kept in a shrinking bracket.

    `f(x, where)` returns (value, slope) for the elements `where`; a slope of NaN falls back
    to bisection. Each element stops once its step is within tol of it, so the elements
    still moving are the only ones evaluated.
    """
    shape = np.shape(lo)
    lo, hi = np.array(lo, dtype=float).ravel(), np.array(hi, dtype=float).ravel()
    x = 0.5 * (lo + hi)
    moving = np.arange(x.size)
    for _ in range(iterations):
        xm, low, high = x[moving], lo[moving], hi[moving]
        value, slope = f(xm, moving)
        low = np.where(value < 0.0, xm, low)
        high = np.where(value > 0.0, xm, high)
        with np.errstate(invalid="ignore", divide="ignore"):
            newton = xm - value / slope
        inside = np.isfinite(newton) & (newton > low) & (newton < high)
        step = np.where(inside, newton, 0.5 * (low + high)) - xm
        step = np.where(value == 0.0, 0.0, step)
        x[moving], lo[moving], hi[moving] = xm + step, low, high
        moving = moving[np.abs(step) > tol * (1.0 + np.abs(xm + step))]
        if moving.size == 0:
            break
    return x.reshape(shape)


def unloaded_link_angle(p: VsaParams, th1: ArrayLike, th2: ArrayLike) -> Array:
    """Exact unloaded link angle (rad) at the motor angles (rad)."""
    return equilibrium(p, th1, th2).link_rad


def eq19_link_angle(p: VsaParams, th1: ArrayLike, th2: ArrayLike) -> Array:
    """Paper eq. 19: unloaded link angle ~ (th1 - th2 / 2) / N (rad)."""
    return (np.asarray(th1, dtype=float) - 0.5 * np.asarray(th2, dtype=float)) / p.harmonic_ratio


def stiffness_at(p: VsaParams, th2: ArrayLike, tau_ext: ArrayLike = 0.0) -> Array:
    """Link stiffness (N m/rad) at preset th2 (rad) under the link torque `tau_ext` (N m)."""
    return equilibrium(p, 0.0, th2, tau_ext).stiffness_nm_per_rad


def preset_for_stiffness(p: VsaParams, sigma_nm_per_rad: ArrayLike) -> Array:
    """Preset th2 >= 0 (rad) whose unloaded link stiffness is `sigma_nm_per_rad` (N m/rad).

    Raises ValueError below the stiffness of preset 0.
    """
    sigma = np.asarray(sigma_nm_per_rad, dtype=float)
    softest = float(stiffness_at(p, 0.0))
    if np.any(sigma < softest):
        raise ValueError(f"no preset is softer than {softest:.4g} N m/rad")
    n = p.harmonic_ratio
    top = (1.0 - 1e-9) * (2.0 * n + 1.0) * min(p.spring1.travel_rad, p.spring2.travel_rad)

    flat_sigma = sigma.ravel()

    def excess(th2: Array, where: IntArray) -> tuple[Array, Array]:
        return stiffness_at(p, th2) - flat_sigma[where], np.full_like(th2, np.nan)

    return solve_increasing(excess, np.zeros_like(sigma), np.full_like(sigma, top), tol=1e-12)


def motor1_for_link(p: VsaParams, link_rad: ArrayLike, th2: ArrayLike,
                    tau_ext: ArrayLike = 0.0) -> Array:
    """th1 (rad) that holds the link at `link_rad` at preset th2 under `tau_ext` (exact eq. 21)."""
    n = p.harmonic_ratio
    c = equilibrium(p, 0.0, th2, tau_ext).c_rad
    return (n + 1.0) * np.asarray(link_rad, dtype=float) - n * c


def eq21_motor1(p: VsaParams, link_rad: ArrayLike, th2: ArrayLike) -> Array:
    """Paper eq. 21 with eq. 19: th1 = N q + th2 / 2 holds the link while th2 changes (rad)."""
    return p.harmonic_ratio * np.asarray(link_rad, dtype=float) + 0.5 * np.asarray(th2,
                                                                                  dtype=float)


# --- limits ------------------------------------------------------------------------------


def _held_margins(p: VsaParams, th2: float, direction: int, tau: Array, motor2: bool,
                  spring_torque_limit_nm: float) -> Array:
    """Smallest remaining margins (relative, > 0: held) at the loads direction * tau (N m,
    an array) and preset th2 (rad): of motor 2 (when `motor2`) and of both springs against
    their rating; -1 where the springs cannot carry the load at all."""
    load = direction * np.asarray(tau, dtype=float)
    margins = np.full(load.shape, -1.0)
    try:
        held = carried(p, th2, load)
    except ValueError:
        return margins
    if held.any():
        eq = equilibrium(p, 0.0, th2, load[held])
        springs = 1.0 - np.maximum(np.abs(p.spring1.torque(eq.c_rad)),
                                   np.abs(p.spring2.torque(eq.f2_rad))) / spring_torque_limit_nm
        margins[held] = springs if not motor2 else np.minimum(
            springs, 1.0 - np.abs(eq.motor_torques_nm[1]) / p.motor2.max_torque_nm)
    return margins


def _first_loss(margins: Callable[[Array], Array], upper: float, samples: int = 200) -> float:
    """The smallest tau in [0, upper] where `margins(tau)` first drops below 0, else upper:
    the grid in one vectorised call, then the root in the first interval that loses."""
    from scipy.optimize import brentq  # here, not at import: `bench show` stays fast

    grid = np.linspace(0.0, upper, samples + 1)
    lost = np.flatnonzero(margins(grid[1:]) < 0.0)
    if lost.size == 0:
        return upper
    i = int(lost[0])
    return brentq(lambda tau: float(margins(np.array([tau]))[0]), grid[i], grid[i + 1],
                  xtol=1e-9)


def max_link_torque(p: VsaParams, th2: float, direction: int = 1,
                    spring_torque_limit_nm: float = math.inf) -> float:
    """Largest |tau_ext| (N m) held at preset th2 (rad) with the load sign `direction`; scalar.

    Motor 1 holds tau_ext / (stage (N + 1)), motor 2 the preload tau_s2 / (stage (N + 1));
    the torque ends where the first of them reaches its `max_torque_nm` (static: no friction)
    or a spring its rating `spring_torque_limit_nm` (N m), or the springs their travel.
    """
    def margins(tau: Array) -> Array:
        return _held_margins(p, th2, direction, tau, True, spring_torque_limit_nm)

    if margins(np.zeros(1))[0] < 0.0:
        raise ValueError(f"motor 2 or the springs cannot hold preset {th2} rad")
    return _first_loss(margins, p.motor_to_link_ratio * p.motor1.max_torque_nm)


def rated_link_torque(p: VsaParams, th2: float, direction: int,
                      spring_torque_limit_nm: float, upper_nm: float) -> float:
    """Largest |tau_ext| (N m, up to `upper_nm`) at preset th2 (rad) with the load sign
    `direction` before a spring reaches `spring_torque_limit_nm` (N m); scalar."""
    return _first_loss(lambda tau: _held_margins(p, th2, direction, tau, False,
                                                 spring_torque_limit_nm), upper_nm)


def motor_torque_law(motor: MotorParams) -> Callable[[float, float], float]:
    """motor_shaft_torque of `motor` as a function of (command (N m), shaft speed (rad/s)),
    its constants bound once: the plant calls it twice per substep."""
    stall, no_load, top = motor.stall_torque_nm, motor.no_load_speed_rad_s, motor.max_torque_nm
    coulomb, knee = motor.coulomb_friction_nm, motor.friction_speed_rad_s
    viscous = motor.viscous_friction_nm_s_per_rad

    def shaft_torque(command_nm: float, speed_rad_s: float) -> float:
        line = stall * speed_rad_s / no_load
        upper, lower = stall - line, -stall - line
        if upper > top:
            upper = top
        if lower < -top:
            lower = -top
        torque = lower if command_nm < lower else command_nm
        if torque > upper:
            torque = upper
        return torque - (coulomb * speed_rad_s / (abs(speed_rad_s) + knee)
                         + viscous * speed_rad_s)

    return shaft_torque


def motor_shaft_torque(motor: MotorParams, command_nm: float, speed_rad_s: float) -> float:
    """Net torque on the rotor (N m) for a torque command at a shaft speed (rad/s); scalar.

    The command is clipped to the amplifier and supply-voltage limits, friction is subtracted.
    """
    return motor_torque_law(motor)(command_nm, speed_rad_s)


def motor_top_speed(motor: MotorParams, viscous_load_nm_s_per_rad: float = 0.0) -> float:
    """Steady shaft speed (rad/s) at full activation against friction and a viscous load."""
    from scipy.optimize import brentq  # here, not at import: `bench show` stays fast

    def net(speed: float) -> float:
        return (motor_shaft_torque(motor, motor.max_torque_nm, speed)
                - viscous_load_nm_s_per_rad * speed)

    return brentq(net, 0.0, motor.no_load_speed_rad_s, xtol=1e-9)


def link_speed_max(p: VsaParams) -> float:
    """No-load link speed (rad/s) with the springs still (motor 2 holding the preset).

    Motor 1 at full activation against its friction and the link damping, which it sees
    through stage x (N + 1).
    """
    gear = p.motor_to_link_ratio
    return motor_top_speed(p.motor1, p.link_damping_nm_s_per_rad / gear**2) / gear


def preset_transfer_time(p: VsaParams, th2_from: float, th2_to: float,
                         samples: int = 400) -> float:
    """Time (s) motor 2 needs from rest at full activation to move the preset th2 (rad); scalar.

    Motor 2 works against its friction and the preload torque of S2 (unloaded equilibrium,
    link held by motor 1 per eq. 21); the inertia of the spring nodes, reflected through
    stage x (2 N + 1), is neglected. This is the paper's T_sigma: braking starts on arrival.
    """
    from scipy.integrate import solve_ivp  # here, not at import: `bench show` stays fast

    g, motor = p.stage_ratio, p.motor2
    direction = math.copysign(1.0, th2_to - th2_from)
    grid = np.linspace(th2_from, th2_to, samples)
    preload = equilibrium(p, 0.0, grid).motor_torques_nm[1]
    if direction < 0.0:
        grid, preload = grid[::-1], preload[::-1]

    def motion(_t: float, state: Array) -> list[float]:
        angle, speed = state
        load = float(np.interp(angle / g, grid, preload))
        drive = motor_shaft_torque(motor, direction * motor.max_torque_nm, speed)
        return [speed, (drive - load) / motor.rotor_inertia_kg_m2]

    def arrived(_t: float, state: Array) -> float:
        return state[0] - g * th2_to

    arrived.terminal = True  # type: ignore[attr-defined]
    top = motor_top_speed(motor)
    horizon = 10.0 * (g * abs(th2_to - th2_from) / top + top * motor.rotor_inertia_kg_m2
                      / motor.max_torque_nm)
    result = solve_ivp(motion, (0.0, horizon), [g * th2_from, 0.0], events=arrived,
                       rtol=1e-9, atol=1e-9, max_step=horizon / 200.0)
    if not result.t_events[0].size:
        raise ValueError(f"motor 2 does not reach preset {th2_to} rad from {th2_from} rad")
    return float(result.t_events[0][0])


DATASHEET_UNITS = {"tau_max": "N m", "sigma_max": "N m/rad", "sigma_max_unloaded": "N m/rad",
                   "sigma_min_unloaded": "N m/rad", "stiffness_velocity": "N m/(rad s)",
                   "omega_max": "rad/s", "settling_time": "s"}
"""Unit of each Table I figure, by the measurement names of the datasheet procedure."""


@dataclass(frozen=True)
class Datasheet:
    """The paper's Table I figures (SI) of one parameter set, with the inputs echoed."""

    tau_max: float
    sigma_max: float
    sigma_max_unloaded: float
    sigma_min_unloaded: float
    stiffness_velocity: float
    omega_max: float
    settling_time: float
    params: VsaParams = field(repr=False)

    def figures(self) -> dict[str, float]:
        """The figures by their measurement names (units in DATASHEET_UNITS)."""
        return {name: getattr(self, name) for name in DATASHEET_UNITS}


def datasheet(p: VsaParams, spring_torque_limit_nm: float = math.inf) -> Datasheet:
    """Table I of `p`, every figure from the model, the springs rated `spring_torque_limit_nm`.

    tau_max: the smaller of `max_link_torque` in both directions at preset_max (the torque
    the actuator holds both ways at maximum activation); sigma_max: the larger of the link
    stiffnesses at the two directions' maximum torques there (the stiffness reached at
    maximum motor activation, paper Sec. II); sigma_max_unloaded / sigma_min_unloaded:
    unloaded at presets preset_max and 0; settling_time: T_sigma of `preset_transfer_time`
    from preset_max to 0; stiffness_velocity: their stiffness difference over T_sigma;
    omega_max: `link_speed_max`.
    """
    top = p.preset_max_rad
    plateaus = {sign: max_link_torque(p, top, sign, spring_torque_limit_nm) for sign in (1, -1)}
    sigma_top, sigma_bottom = stiffness_at(p, [top, 0.0])
    settling = preset_transfer_time(p, top, 0.0)
    return Datasheet(
        tau_max=min(plateaus.values()),
        sigma_max=max(float(stiffness_at(p, top, sign * tau)) for sign, tau in plateaus.items()),
        sigma_max_unloaded=float(sigma_top),
        sigma_min_unloaded=float(sigma_bottom),
        stiffness_velocity=float(sigma_top - sigma_bottom) / settling,
        omega_max=link_speed_max(p),
        settling_time=settling,
        params=p,
    )
