"""Torque and speed limits of the VSA-HD (paper Table I: tau_M, sigma_M, omega).

Maximum torque (output clamped with the bar hanging, q = 0, at the rated preset): motor 1 ramps
the output torque (procedures.vsa.paths.clamp_plan: its loop follows the described model's
winding with the holding torque fed forward, so it damps the clamped rotor on the stiff springs,
which an open-loop torque ramp leaves ringing) towards `overdrive` times what its drive's torque
limit could give, which the motor cannot reach: its loop saturates, the motor stalls at its
amplifier limit and the clamp's torque sensor reads the plateau, the largest torque of that
direction (at standstill, so without friction). Where the springs are so far off the described
ones that the ramp's end does not saturate the loop, motor 1 pushes on, th1 moving at a rate
proportional to the torque still missing, until it does. Motor 2 holds the preset against
the springs' preload, which the load raises in one direction: where its limit binds first,
its loop saturates and the push ends there too, the preset about to slip; that plateau is the
largest torque of that direction at the rated preset (models.vsa.max_link_torque: the first
motor at its limit). The same negative; tau_M is the smaller plateau. A ramp never goes
beyond `SPRING_CAP` of what the described springs carry at their rating: where that binds
first, the plateaus are not maximum activation and tau_M, sigma_M are not measured. A ramp,
not a step: a step would overshoot into the springs' rating.

sigma_M is the stiffness reached at maximum motor activation (paper Sec. II), defined once for
the measurement and the simulated plant's truth (models.vsa.datasheet): the larger of the link
stiffnesses at the two plateaus. With the link clamped, the spring angle c = ((N + 1) q - th1)
/ N moves with th1 only, so sigma = (N + 1) dT / dth1 with T the sensor torque. The curve T(th1)
steepens like T^3 towards the plateau (the four-bar nears its toggle), too steeply for a local
polynomial on the quantised motor angle, so the spring model is fitted to both ramps
(procedures.vsa.spring_fit.fit_clamped: the torque scale and the clamp angle) and each
plateau's stiffness is its link stiffness at the plateau's motor angles. The fitted torque
scale is a cross-check of the torque-deformation fit (procedures.vsa.consistency).

No-load speed (test mass off, bar only, at the rated preset: springs still): the link starts at
`speed_start_rad`, motor 1 runs at maximum activation until the link passes `speed_end_rad`,
then brakes at maximum activation. Where |q| <= `speed_window_rad`, well after the motor has
reached its top speed, two fits (models.fits.fit_linear): motor 1's shaft angle against the
link angle and sin q gives the motor-to-link ratio G (the sin q term takes the springs'
deflection under the bar's gravity), and the shaft speed against sin q and cos q gives the
shaft speed without the bar's gravity: its torque slows the motor (the sin q term), and the
rate at which it deflects the springs, with the motor's lag behind that load, changes the
speed by a term in cos q, largest at q = 0, where it is about 20 ppm of the speed (a fit
against sin q alone took it for the no-load speed, 0.8 of its interval off the truth); both
vanish with the gravity, which leaves the intercept. omega is that over G: the speed the
motor reaches against no load but its friction and the link damping. (The link encoder's own
speed differs from it by the springs' deflection rate too.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydantic import Field

from drivers.errors import BusTimeout
from models import vsa
from models.fits import fit_linear, student_t95
from procedures.base import ProcedureParameters, RunContext
from procedures.vsa.actuator import TRACE_COLUMNS, Phase, VsaActuator
from procedures.vsa.paths import clamp_plan
from procedures.vsa.setup import VsaSetup
from procedures.vsa.spring_fit import SpringModelFit, fit_clamped

SPRING_CAP = 0.9
"""Fraction of what the described springs carry at their rating that a clamp ramp may reach."""


class LimitSchedule(ProcedureParameters):
    """Clamp and speed tests (s, rad, fractions)."""

    ramp_s: float = Field(1.5, gt=0.0, le=30.0)
    """Ramp of the output torque from zero towards overdrive x the drive's limit."""
    overdrive: float = Field(1.3, ge=1.05, le=2.0)
    push_gain_rad_per_nm_s: float = Field(0.2, gt=0.0, le=2.0)
    """Past the ramp's end, until motor 1's loop saturates (springs off nominal), th1 moves
    at this gain times the torque still missing to the ramp's aim."""
    push_max_s: float = Field(2.0, gt=0.0, le=30.0)
    hold_s: float = Field(0.2, gt=0.0, le=10.0)
    preset_pace_rad_s: float = Field(150.0, gt=0.0, le=300.0)
    preset_move_min_s: float = Field(0.2, gt=0.0, le=10.0)
    link_move_s: float = Field(1.0, gt=0.0, le=10.0)
    speed_start_rad: float = Field(-1.5, ge=-1.8, le=0.0)
    speed_end_rad: float = Field(1.5, ge=0.0, le=1.8)
    speed_window_rad: float = Field(1.1, gt=0.0, le=1.6)
    speed_run_max_s: float = Field(3.0, gt=0.0, le=30.0)
    """Longest speed run (acceleration and braking) before the run aborts as stuck."""
    clamp_sensor_uncertainty: float = Field(0.002, ge=0.0, le=0.2)
    """Relative 95 % calibration uncertainty of the clamp's torque sensor."""


@dataclass(frozen=True)
class ClampPlateau:
    """One direction's plateau: the hold's mean sensor torque (N m), motor angles th1, th2
    (rad, after the stage), and what limited it: "motor 1" or "motor 2" at maximum
    activation, or "springs" when the described springs' rating stopped the push first."""

    torque_nm: float
    th1_rad: float
    th2_rad: float
    limited_by: str

    @property
    def spring_limited(self) -> bool:
        """The described springs' rating, not maximum activation, ended the push."""
        return self.limited_by == "springs"


@dataclass(frozen=True)
class ClampData:
    """Clamp test as recorded: both ramps' rising parts with neither loop saturated
    (TRACE_COLUMNS) and each direction's plateau (positive: the sensor reads > 0)."""

    ramps: np.ndarray
    positive: ClampPlateau
    negative: ClampPlateau

    @property
    def tau_max_nm(self) -> float:
        """The smaller plateau magnitude (N m): what the actuator holds both ways."""
        return min(abs(self.positive.torque_nm), abs(self.negative.torque_nm))

    @property
    def spring_limited(self) -> bool:
        """The springs' rating, not maximum activation, ended a ramp."""
        return self.positive.spring_limited or self.negative.spring_limited


@dataclass(frozen=True)
class ClampResult:
    """Clamp test analysed: the data, the spring model fitted to both ramps, the link
    stiffness (N m/rad) at each plateau with its 95 % interval (low, high), and sigma_M, the
    larger of the two (the stiffness reached at maximum motor activation)."""

    data: ClampData
    fit: SpringModelFit
    sigma_positive_nm_per_rad: float
    sigma_positive_ci95_nm_per_rad: tuple[float, float]
    sigma_negative_nm_per_rad: float
    sigma_negative_ci95_nm_per_rad: tuple[float, float]

    @property
    def sigma_max_nm_per_rad(self) -> float:
        """sigma_M (N m/rad)."""
        return max(self.sigma_positive_nm_per_rad, self.sigma_negative_nm_per_rad)

    @property
    def sigma_max_ci95_nm_per_rad(self) -> tuple[float, float]:
        """The 95 % interval (low, high) of sigma_M (N m/rad): that of its plateau."""
        if self.sigma_positive_nm_per_rad >= self.sigma_negative_nm_per_rad:
            return self.sigma_positive_ci95_nm_per_rad
        return self.sigma_negative_ci95_nm_per_rad


@dataclass(frozen=True)
class SpeedResult:
    """Speed run: omega (rad/s), the link speed without the bar's gravity, with its 95 %
    interval (low, high), from the fit of the shaft speed against sin q and cos q in the
    window; the motor-to-link ratio (motor 1's shaft per link angle there) with its 95 %
    interval; and the run's time (s) and link angle (rad)."""

    omega_rad_s: float
    omega_ci95_rad_s: tuple[float, float]
    gear_ratio: float
    gear_ratio_ci95: tuple[float, float]
    time_s: np.ndarray
    link_rad: np.ndarray


def _ramp(actuator: VsaActuator, start_nm: float, end_nm: float, duration_s: float
          ) -> np.ndarray:
    """Output torque ramp from start to end (N m, clamped), from motor 1's present reference;
    the cycles' trace."""
    th1, th2 = actuator.references_rad
    plan = clamp_plan(actuator.model, th2, start_nm, end_nm, duration_s,
                      actuator.ctx.cycle_period_s).from_th1(th1)
    with actuator.capture() as trace:
        actuator.follow(plan, Phase.CLAMP_RAMP)
    return np.array(trace)


def _saturated_motor(actuator: VsaActuator) -> int | None:
    """The motor (1 or 2) whose loop commands its drive's torque limit, or None."""
    for motor, (torque, limit) in enumerate(zip(actuator.motor_torques_nm,
                                                actuator.max_torque_nm, strict=True), start=1):
        if abs(torque) >= limit:
            return motor
    return None


def _push(actuator: VsaActuator, aim_nm: float, cap_nm: float, schedule: LimitSchedule
          ) -> tuple[np.ndarray, str]:
    """Move th1 on, at `push_gain_rad_per_nm_s` times the clamp torque still missing to
    `aim_nm` (N m), until a motor's loop has been saturated (its drive's torque limit) for 20
    cycles: motor 1's, which winds the springs, or motor 2's, which then no longer holds the
    preset against the load; or until the clamp torque reaches `cap_nm` (N m, the described
    springs near their rating). The cycles' trace and what ended it ("motor 1", "motor 2" or
    "springs"). BusTimeout when nothing does within `push_max_s`."""
    dt = actuator.ctx.cycle_period_s
    streak = 0
    with actuator.capture() as trace:
        for _ in range(actuator.cycles(schedule.push_max_s)):
            motor = _saturated_motor(actuator)
            streak = streak + 1 if motor is not None else 0
            if abs(actuator.clamp_torque_nm) >= cap_nm:
                limited_by = "springs"
                break
            if streak >= 20:
                limited_by = f"motor {motor}"
                break
            th1, _ = actuator.references_rad
            missing = aim_nm - actuator.clamp_torque_nm
            actuator.set_reference(th1_rad=th1 + schedule.push_gain_rad_per_nm_s * missing * dt)
            actuator.cycle()
        else:
            raise BusTimeout("a motor to reach its torque limit against the clamp",
                             schedule.push_max_s)
    return np.array(trace).reshape(-1, len(TRACE_COLUMNS)), limited_by


def _plateau(actuator: VsaActuator, duration_s: float, limited_by: str) -> ClampPlateau:
    """Hold the ramp's last references; the hold's second half's mean sensor torque (N m),
    th1 and th2 (rad), and what ended the push (`_push`)."""
    with actuator.capture() as trace:
        actuator.wait(duration_s, Phase.CLAMP_RAMP)
    rows = np.array(trace)
    rows = rows[len(rows) // 2:]
    return ClampPlateau(float(rows[:, 4].mean()), float(rows[:, 1].mean()),
                        float(rows[:, 2].mean()), limited_by)


def _direction(actuator: VsaActuator, sign: float, beyond_nm: float, cap_nm: float,
               schedule: LimitSchedule) -> tuple[np.ndarray, ClampPlateau]:
    """Ramp the clamp torque from 0 towards sign x beyond (N m, within the cap), push on to
    maximum activation, hold; the rise with neither loop saturated and the plateau; ramp back
    to 0."""
    aim = sign * min(beyond_nm, cap_nm)
    ramp = _ramp(actuator, 0.0, aim, schedule.ramp_s)
    push, limited_by = _push(actuator, sign * beyond_nm, cap_nm, schedule)
    rise = np.concatenate([ramp, push])
    plateau = _plateau(actuator, schedule.hold_s, limited_by)
    _ramp(actuator, aim, 0.0, schedule.ramp_s)
    free = np.all(np.abs(rise[:, 5:7]) < np.asarray(actuator.max_torque_nm), axis=1)
    return rise[free], plateau


def clamp_test(ctx: RunContext, actuator: VsaActuator, schedule: LimitSchedule,
               spring_rating_nm: float) -> ClampData:
    """Maximum torque test (module docstring), as recorded; the ramps stay below 90 % of what
    the described springs, rated `spring_rating_nm` (N m), carry."""
    model = actuator.model
    top = model.preset_max_rad
    actuator.move_preset(top, schedule.preset_pace_rad_s, schedule.preset_move_min_s)
    actuator.wait(schedule.hold_s)
    ctx.prompt("clamp_output", "Clamp the output shaft with the bar hanging (q = 0).",
               hold=actuator.cycle)
    beyond = schedule.overdrive * actuator.max_torque_nm[0] * model.motor_to_link_ratio
    rises, plateaus = [], []
    for sign in (1.0, -1.0):  # a positive clamp torque is a negative load on the link
        cap = SPRING_CAP * vsa.rated_link_torque(model, top, -int(sign), spring_rating_nm,
                                                 2.0 * beyond)
        rise, plateau = _direction(actuator, sign, beyond, cap, schedule)
        rises.append(rise)
        plateaus.append(plateau)
    ctx.prompt("release_output", "Release the output clamp.", hold=actuator.cycle)
    actuator.move_preset(top, schedule.preset_pace_rad_s, schedule.preset_move_min_s)
    actuator.wait(schedule.hold_s)
    return ClampData(np.concatenate(rises), plateaus[0], plateaus[1])


def analyse_clamp(data: ClampData, setup: VsaSetup, start: vsa.VsaParams,
                  sensor_uncertainty: float) -> ClampResult:
    """The spring model fitted to both ramps from the springs of `start` (the
    torque-deformation fit's: the ramps run close to the toggle, where a start far off
    leaves the data beyond the trial element's travel), the stiffness at each plateau;
    `sensor_uncertainty` is the clamp sensor's relative 95 % calibration uncertainty."""
    fit = fit_clamped(data.ramps[:, 1], data.ramps[:, 2], data.ramps[:, 4], start,
                      setup.spring_kind, sensor_uncertainty / 1.96)
    sigmas = []
    for plateau in (data.positive, data.negative):
        def stiffness(model: vsa.VsaParams, clamp_rad: float,
                      plateau: ClampPlateau = plateau) -> float:
            return float(vsa.link_stiffness(model, plateau.th1_rad, plateau.th2_rad,
                                            clamp_rad))

        sigmas.append(fit.propagate(start, stiffness))
    (positive, positive_ci), (negative, negative_ci) = sigmas
    return ClampResult(data, fit, positive, positive_ci, negative, negative_ci)


def _speed_run(actuator: VsaActuator, schedule: LimitSchedule) -> np.ndarray:
    """Maximum activation of motor 1 to `speed_end_rad`, then braking to standstill; the
    trace. BusTimeout when the link does not get there within `speed_run_max_s`."""
    limit = actuator.max_torque_nm[0]
    actuator.phase = Phase.SPEED_RUN
    actuator.set_open_loop(0, limit)
    previous = actuator.link_rad
    with actuator.capture() as trace:
        for _ in range(actuator.cycles(schedule.speed_run_max_s)):
            actuator.cycle()
            link = actuator.link_rad
            if link >= schedule.speed_end_rad and actuator.phase is Phase.SPEED_RUN:
                actuator.phase = Phase.BRAKE
                actuator.set_open_loop(0, -limit)
            elif actuator.phase is Phase.BRAKE and link <= previous:
                break
            previous = link
        else:
            raise BusTimeout(f"the link to run to {schedule.speed_end_rad} rad and stop",
                             schedule.speed_run_max_s)
    actuator.hold_here((0,))
    return np.array(trace)


def speed_test(ctx: RunContext, actuator: VsaActuator, setup: VsaSetup,
               schedule: LimitSchedule) -> SpeedResult:
    """No-load speed (module docstring)."""
    top = actuator.model.preset_max_rad
    bar = setup.link_load(mass_hung=False).load
    actuator.move_preset(top, schedule.preset_pace_rad_s, schedule.preset_move_min_s)
    ctx.prompt("unhang_mass", "Take the test mass off the bar.", hold=actuator.cycle)
    actuator.move_link(schedule.speed_start_rad, schedule.link_move_s, bar, mass_hung=False)
    actuator.wait(schedule.hold_s)
    rows = _speed_run(actuator, schedule)
    actuator.move_link(0.0, schedule.link_move_s, bar, mass_hung=False)
    actuator.wait(schedule.hold_s)
    ctx.prompt("hang_mass", "Hang the test mass on the bar again.", hold=actuator.cycle)
    return analyse_speed(rows, setup, schedule.speed_window_rad, ctx.cycle_period_s)


def analyse_speed(rows: np.ndarray, setup: VsaSetup, window_rad: float, cycle_period_s: float
                  ) -> SpeedResult:
    """omega and the motor-to-link ratio of a speed run's trace (module docstring)."""
    filt = setup.analysis_filter(cycle_period_s)
    time, link = rows[:, 0], rows[:, 3]
    shaft = setup.dut.stage_ratio * rows[:, 1]
    q = filt.trim(link)
    window = np.abs(q) <= window_rad
    q = q[window]
    gear = fit_linear(np.column_stack([q, np.sin(q), np.ones_like(q)]), filt.trim(shaft)[window])
    speed = fit_linear(np.column_stack([np.ones_like(q), np.sin(q), np.cos(q)]),
                       filt.rate(shaft)[window])
    ratio, shaft_speed = float(gear.coefficients[0]), float(speed.coefficients[0])
    omega = shaft_speed / ratio
    relative = math.hypot(float(speed.stderr[0]) / shaft_speed, float(gear.stderr[0]) / ratio)
    half = student_t95(min(speed.dof, gear.dof)) * relative * omega
    return SpeedResult(omega, (omega - half, omega + half), ratio, gear.interval95(0), time,
                       link)
