"""Torque and speed limits of the VSA-HD (paper Table I: tau_M, sigma_M, omega).

Maximum torque (output clamped with the bar hanging, q = 0, at the rated preset): motor 1 ramps
the output torque (procedures.vsa.paths.clamp_plan: its loop follows the nominal model's winding
with the holding torque fed forward, so it damps the clamped rotor on the stiff springs, which
an open-loop torque ramp leaves ringing) towards `overdrive` times what its drive's torque limit
could give, which the motor cannot reach: its loop saturates, the motor stalls at its amplifier
limit and the clamp's torque sensor reads the plateau, the largest torque of that direction (at
standstill, so without friction). Where the springs are so far off nominal that the ramp's end
does not saturate the loop, motor 1 pushes on, th1 moving at a rate proportional to the torque
still missing, until it does. The same negative; tau_M is the smaller. A ramp, not a step: a
step would overshoot into the springs' rating. sigma_M is the link stiffness at tau_M: with the
link clamped, the spring angle c = ((N + 1) q - th1) / N moves with th1 only, so sigma = (N + 1)
dT / dth1 with T the sensor torque. The curve T(th1) steepens like T^3 towards tau_M (the
four-bar nears its toggle), too steeply for a local polynomial on the quantised motor angle, so
the spring model is fitted to the positive ramp (procedures.vsa.spring_fit.fit_clamped: spring
parameters and the clamp angle) and sigma_M is its link stiffness at the plateau's motor angles.
The fitted springs are a cross-check of the torque-deformation fit.

No-load speed (test mass off, bar only, at the rated preset: springs still): the link starts at
`speed_start_rad`, motor 1 runs at maximum activation until the link passes `speed_end_rad`,
then brakes at maximum activation. omega is the slope of a straight line
(models.fits.fit_line) through link angle against time where |q| <= `speed_window_rad`, well
after the motor has reached its top speed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydantic import Field

from drivers.errors import BusTimeout
from models import vsa
from models.fits import LineFit, fit_line
from procedures.base import ProcedureParameters, RunContext
from procedures.vsa.actuator import TRACE_COLUMNS, Phase, VsaActuator
from procedures.vsa.paths import clamp_plan
from procedures.vsa.setup import ActuatorParameters
from procedures.vsa.spring_fit import SpringFit, fit_clamped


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


@dataclass(frozen=True)
class ClampData:
    """Clamp test as recorded: the positive ramp's trace (TRACE_COLUMNS) and each plateau's
    mean sensor torque (N m) and motor angles (rad, after the stage)."""

    ramp: np.ndarray
    positive: tuple[float, float, float]
    negative: tuple[float, float, float]

    @property
    def tau_max_nm(self) -> float:
        """The smaller plateau magnitude (N m)."""
        return min(abs(self.positive[0]), abs(self.negative[0]))


@dataclass(frozen=True)
class ClampResult:
    """Clamp test analysed: the data, the spring model fitted to the positive ramp and
    sigma_M (N m/rad) at the positive plateau with its 95 % half interval."""

    data: ClampData
    fit: SpringFit
    sigma_max_nm_per_rad: float
    sigma_max_ci95_nm_per_rad: float


@dataclass(frozen=True)
class SpeedResult:
    """Speed run: the line fit of the link angle (slope = omega, rad/s) and the run's
    time (s) and link angle (rad)."""

    fit: LineFit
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


def _push(actuator: VsaActuator, aim_nm: float, schedule: LimitSchedule) -> np.ndarray:
    """Move th1 on, at `push_gain_rad_per_nm_s` times the clamp torque still missing to
    `aim_nm` (N m), until motor 1's loop has been saturated (its drive's torque limit) for 20
    cycles; the cycles' trace. BusTimeout when it does not saturate within `push_max_s`."""
    limit, dt = actuator.max_torque_nm[0], actuator.ctx.cycle_period_s
    saturated = 0
    with actuator.capture() as trace:
        for _ in range(actuator.cycles(schedule.push_max_s)):
            saturated = saturated + 1 if abs(actuator.motor_torques_nm[0]) >= limit else 0
            if saturated >= 20:
                break
            th1, _ = actuator.references_rad
            missing = aim_nm - actuator.clamp_torque_nm
            actuator.set_reference(th1_rad=th1 + schedule.push_gain_rad_per_nm_s * missing * dt)
            actuator.cycle()
        else:
            raise BusTimeout("motor 1 to reach its torque limit against the clamp",
                             schedule.push_max_s)
    return np.array(trace).reshape(-1, len(TRACE_COLUMNS))


def _plateau(actuator: VsaActuator, duration_s: float) -> tuple[float, float, float]:
    """Hold the ramp's last references; the hold's second half's mean sensor torque (N m),
    th1 and th2 (rad)."""
    with actuator.capture() as trace:
        actuator.wait(duration_s, Phase.CLAMP_RAMP)
    rows = np.array(trace)
    rows = rows[len(rows) // 2:]
    return float(rows[:, 4].mean()), float(rows[:, 1].mean()), float(rows[:, 2].mean())


def clamp_test(ctx: RunContext, actuator: VsaActuator, schedule: LimitSchedule) -> ClampData:
    """Maximum torque test (module docstring), as recorded."""
    top = actuator.model.preset_max_rad
    actuator.move_preset(top, schedule.preset_pace_rad_s, schedule.preset_move_min_s)
    actuator.wait(schedule.hold_s)
    ctx.prompt("clamp_output", "Clamp the output shaft with the bar hanging (q = 0).",
               hold=actuator.cycle)
    beyond = schedule.overdrive * actuator.max_torque_nm[0] * actuator.model.motor_to_link_ratio
    rise = np.concatenate([_ramp(actuator, 0.0, beyond, schedule.ramp_s),
                           _push(actuator, beyond, schedule)])
    rise = rise[rise[:, 5] < actuator.max_torque_nm[0]]  # the loop not yet saturated
    positive = _plateau(actuator, schedule.hold_s)
    _ramp(actuator, beyond, 0.0, schedule.ramp_s)
    _ramp(actuator, 0.0, -beyond, schedule.ramp_s)
    _push(actuator, -beyond, schedule)
    negative = _plateau(actuator, schedule.hold_s)
    _ramp(actuator, -beyond, 0.0, schedule.ramp_s)
    ctx.prompt("release_output", "Release the output clamp.", hold=actuator.cycle)
    actuator.move_preset(top, schedule.preset_pace_rad_s, schedule.preset_move_min_s)
    actuator.wait(schedule.hold_s)
    return ClampData(rise, positive, negative)


def analyse_clamp(data: ClampData, params: ActuatorParameters, start: vsa.VsaParams
                  ) -> ClampResult:
    """The spring model fitted to the positive ramp from the springs of `start` (the
    torque-deformation fit's: the ramp runs close to the toggle, where a start far off
    leaves the data beyond the trial element's travel), sigma_M at the plateau."""
    fit = fit_clamped(data.ramp[:, 1], data.ramp[:, 2], data.ramp[:, 4], start,
                      params.spring_kind)
    _, th1, th2 = data.positive
    sigma, ci95 = fit.propagate(start, lambda model, clamp_rad: float(
        vsa.link_stiffness(model, th1, th2, clamp_rad)))
    return ClampResult(data, fit, sigma, ci95)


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


def speed_test(ctx: RunContext, actuator: VsaActuator, params: ActuatorParameters,
               schedule: LimitSchedule) -> SpeedResult:
    """No-load speed (module docstring)."""
    top = actuator.model.preset_max_rad
    bar = params.link_load(mass_hung=False).load
    actuator.move_preset(top, schedule.preset_pace_rad_s, schedule.preset_move_min_s)
    ctx.prompt("unhang_mass", "Take the test mass off the bar.", hold=actuator.cycle)
    actuator.move_link(schedule.speed_start_rad, schedule.link_move_s, bar, mass_hung=False)
    actuator.wait(schedule.hold_s)
    rows = _speed_run(actuator, schedule)
    actuator.move_link(0.0, schedule.link_move_s, bar, mass_hung=False)
    actuator.wait(schedule.hold_s)
    ctx.prompt("hang_mass", "Hang the test mass on the bar again.", hold=actuator.cycle)
    time, link = rows[:, 0], rows[:, 3]
    window = np.abs(link) <= schedule.speed_window_rad
    return SpeedResult(fit_line(time[window], link[window]), time, link)
