"""Stiffness settling of the VSA-HD (paper Sec. V-C, Fig. 14): schedule and analysis.

From each of the symmetric presets +/- rated (maximum stiffness) motor 2 runs at maximum
activation (open loop at its drive's torque limit) towards preset 0 (minimum stiffness) while
motor 1, in its position loop, compensates every cycle so that the link stays put (exact
eq. 21 on the measured q2, one cycle ahead). When q2 enters the settling band around the
target motor 2 brakes at maximum activation until it stops, then its loop holds it.

Settling time T_sigma: from the first cycle of maximum activation until q2 first enters the
band |q2 - target| <= band, band = `band_fraction` of the transfer (default 0.1 %: 0.15 rad
of the 150 rad rated transfer, where the nominal unloaded stiffness is within 0.0002 % of its
minimum), interpolated between cycles. This is the paper's definition: braking starts on
arrival, and the braking overshoot (about 10 rad of q2 on the nominal actuator) runs on where
the stiffness is flat (within 1 % of the minimum there); the overshoot and the link's largest
excursion are reported. Stiffness velocity: (sigma-bar_M - sigma_min) / T_sigma with the unloaded
stiffnesses at the two presets: from a torque-deformation run, or probed here with a small
torque cycle at each and the spring model fitted to both (procedures.vsa.spring_fit).

And back: from preset 0 motor 2 runs at maximum activation towards the start preset and brakes
where the remaining travel equals its braking distance (nominal rotor inertia, 80 % of the
nominal braking torque), so it stops short of the rated preset and the springs' toggle; its
loop finishes the move.
The return time (to the band) is reported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydantic import Field

from drivers.errors import BusTimeout
from models import vsa
from procedures.base import ProcedureParameters, RunContext
from procedures.vsa.actuator import Phase, VsaActuator
from procedures.vsa.deformation import PresetVisit, Sweep
from procedures.vsa.dynamics import filter_sweep
from procedures.vsa.mismatch import check_gravity_moment
from procedures.vsa.paths import Compensation
from procedures.vsa.setup import VsaSetup
from procedures.vsa.spring_fit import SpringModelFit, fit_sweeps

BRAKE_MARGIN = 0.8
"""Fraction of the nominal braking torque (the smaller of the drive's limit and the nominal
motor's) the early braking counts on, so that it stops short rather than beyond."""


class SettlingSchedule(ProcedureParameters):
    """Stiffness-settling schedule (fractions, s, N m, rad/s)."""

    band_fraction: float = Field(0.001, gt=0.0, le=0.05)
    """Settling band as a fraction of the transfer |start - target|."""
    hold_s: float = Field(0.3, ge=0.0, le=10.0)
    """Hold after each preset move and each braking."""
    brake_max_s: float = Field(0.3, gt=0.0, le=5.0)
    activation_max_s: float = Field(3.0, gt=0.0, le=30.0)
    """Longest maximum activation before the run aborts as stuck."""
    preset_pace_rad_s: float = Field(150.0, gt=0.0, le=300.0)
    preset_move_min_s: float = Field(0.2, gt=0.0, le=10.0)
    probe_torque_nm: float = Field(1.0, gt=0.0, le=9.5)
    """Torque amplitude of the stiffness probe at the rated preset (when no stiffnesses are
    given)."""
    load_check_torque_nm: float = Field(4.0, gt=0.0, le=9.5)
    """Torque amplitude of the probe at preset 0, which also checks the gravity moment
    (procedures.vsa.dut_check): the wider the swing, the better the check."""
    probe_motor_pace_rad_s: float = Field(3.0, gt=0.0, le=3.0)
    probe_link_pace_rad_s: float = Field(0.5, gt=0.0, le=3.0)


@dataclass(frozen=True)
class SettlingRun:
    """One transfer at maximum activation: time from activation (s) and q2 (rad) from the
    start of activation to the end of braking; settling and return times (s), braking
    overshoot beyond the target (rad) and the largest |link angle| (rad)."""

    start_rad: float
    target_rad: float
    time_s: np.ndarray
    th2_rad: np.ndarray
    settling_time_s: float
    overshoot_rad: float
    link_excursion_rad: float
    return_time_s: float


@dataclass(frozen=True)
class SettlingRecord:
    """The symmetric runs as recorded, the band (rad and fraction of the transfer) and the
    probe sweeps (none when the stiffnesses come from elsewhere)."""

    runs: tuple[SettlingRun, ...]
    band_rad: float
    band_fraction: float
    probes: tuple[Sweep, ...]

    def result(self, unloaded: tuple[float, float], source: str,
               probe_fit: SpringModelFit | None = None) -> SettlingResult:
        """The analysed result with the unloaded stiffnesses (sigma-bar_M, sigma_min) in
        N m/rad and where they come from."""
        return SettlingResult(self.runs, self.band_rad, unloaded[0], unloaded[1], source,
                              self.band_fraction, probe_fit)


@dataclass(frozen=True)
class SettlingResult:
    """The symmetric runs, the band (rad and fraction), the stiffnesses used (N m/rad) and
    their source, the probes' spring fit if they were probed."""

    runs: tuple[SettlingRun, ...]
    band_rad: float
    sigma_max_unloaded: float
    sigma_min_unloaded: float
    stiffness_source: str
    band_fraction: float
    probe_fit: SpringModelFit | None

    @property
    def description(self) -> str:
        """How the runs were made, for the report."""
        top = max(abs(r.start_rad) for r in self.runs)
        return (f"Maximum activation of motor 2 from ±{top:.4g} rad to 0 with motor 1 "
                f"compensating; settling band ±{self.band_rad:.3g} rad of q2 "
                f"({100 * self.band_fraction:g} % of the transfer); unloaded stiffnesses "
                f"from {self.stiffness_source}.")

    @property
    def settling_time_s(self) -> float:
        """Mean settling time of the symmetric runs (s)."""
        return float(np.mean([r.settling_time_s for r in self.runs]))

    @property
    def asymmetry(self) -> float:
        """|T(+) - T(-)| / mean T of the symmetric runs."""
        times = [r.settling_time_s for r in self.runs]
        return (max(times) - min(times)) / self.settling_time_s

    @property
    def stiffness_velocity(self) -> float:
        """(sigma-bar_M - sigma_min) / T_sigma (N m/(rad s))."""
        return (self.sigma_max_unloaded - self.sigma_min_unloaded) / self.settling_time_s


def _crossing_time(t0: float, a: float, t1: float, b: float, level: float) -> float:
    """Time (s) between samples (t0, a), (t1, b) where the linear interpolant reaches level."""
    return t1 if b == a else t0 + (level - a) / (b - a) * (t1 - t0)


class _Transfer:
    """Maximum activation of motor 2 from where it is towards `target_rad`, motor 1
    compensating; `run` returns the trace until motor 2 has stopped."""

    def __init__(self, actuator: VsaActuator, compensation: Compensation) -> None:
        self.actuator = actuator
        self.compensation = compensation
        self.dt = actuator.ctx.cycle_period_s

    def _compensate(self, th2: float, th2_previous: float) -> None:
        ahead = 2.0 * th2 - th2_previous  # q2 one cycle ahead
        self.actuator.set_reference(th1_rad=self.compensation.th1_rad(ahead))

    def run(self, target_rad: float, band_rad: float, schedule: SettlingSchedule,
            brake_early: bool) -> tuple[list[tuple[float, ...]], float]:
        """Accelerate, brake (at the band, or where the braking distance equals the remaining
        travel with `brake_early`), stop; returns (trace, band entry time from start in s,
        NaN if the band was not reached while accelerating)."""
        a, stage = self.actuator, self.actuator.stage
        limit = a.max_torque_nm[1]
        th2 = th2_previous = a.th2_rad
        sign = math.copysign(1.0, target_rad - th2)
        braking_nm = BRAKE_MARGIN * min(limit, a.model.motor2.max_torque_nm)
        deceleration = braking_nm / a.model.motor2.rotor_inertia_kg_m2 / stage  # th2, rad/s^2
        start = a.ctx.time_s
        entry = math.nan
        braking = False
        a.phase = Phase.ACTIVATION
        a.set_open_loop(1, sign * limit)
        with a.capture() as trace:
            for _ in range(a.cycles(schedule.activation_max_s + schedule.brake_max_s)):
                self._compensate(th2, th2_previous)
                time_before = a.ctx.time_s
                a.cycle()
                th2_previous, th2 = th2, a.th2_rad
                speed = (th2 - th2_previous) / self.dt
                if not braking:
                    remaining = sign * (target_rad - th2)
                    if math.isnan(entry) and remaining <= band_rad:
                        entry = _crossing_time(time_before, sign * (target_rad - th2_previous),
                                               a.ctx.time_s, remaining, band_rad) - start
                    stopping = speed * speed / (2.0 * deceleration) + 2.0 * abs(speed) * self.dt
                    if remaining <= band_rad or (brake_early and remaining <= stopping):
                        braking = True
                        a.phase = Phase.BRAKE
                        a.set_open_loop(1, -sign * limit)
                elif sign * speed <= 0.0:
                    break
            else:
                raise BusTimeout(f"motor 2 to reach preset {target_rad:.4g} rad and stop at "
                                 "maximum activation", a.ctx.time_s - start)
        a.hold_here((1,))
        return trace, entry


def probe(ctx: RunContext, actuator: VsaActuator, setup: VsaSetup,
          schedule: SettlingSchedule, presets_rad: tuple[float, ...]) -> list[Sweep]:
    """A torque cycle at each preset (rad), for the unloaded stiffnesses: the first (preset 0)
    of `load_check_torque_nm`, which checks the gravity moment (procedures.vsa.dut_check),
    the others of `probe_torque_nm`."""
    sweeps = []
    for n, preset in enumerate(presets_rad):
        amplitude = schedule.load_check_torque_nm if n == 0 else schedule.probe_torque_nm
        visit = PresetVisit(schedule.preset_pace_rad_s, schedule.preset_move_min_s,
                            schedule.hold_s, amplitude, schedule.probe_motor_pace_rad_s,
                            schedule.probe_link_pace_rad_s)
        sweeps.append(visit.sweep(actuator, setup, preset, n))
        if n == 0:
            check_gravity_moment(ctx, setup, sweeps[0].trace)
    return sweeps


def probed_unloaded(sweeps: list[Sweep], setup: VsaSetup, cycle_period_s: float
                    ) -> tuple[SpringModelFit, tuple[float, float]]:
    """The spring model fitted to the probe sweeps (preset 0 first, then the rated preset)
    and its zero-load stiffnesses at the rated preset and at preset 0 (N m/rad)."""
    filt = setup.analysis_filter(cycle_period_s)
    nominal = setup.nominal()
    filtered = [filter_sweep(filt, setup.link_load(), nominal, s.preset_rad, s.trace[:, 1],
                             s.trace[:, 2], s.trace[:, 3]) for s in sweeps]
    fit = fit_sweeps(filtered, filt, nominal, setup.spring_kind,
                     max(1, round(setup.filter_width_s / cycle_period_s)),
                     setup.load_uncertainty)
    model = fit.model(nominal)
    bottom, top = (float(vsa.stiffness_at(model, s.preset_rad)) for s in sweeps)
    return fit, (top, bottom)


def run_settling(ctx: RunContext, actuator: VsaActuator, setup: VsaSetup,
                 schedule: SettlingSchedule, probe_stiffness: bool = True,
                 progress: tuple[float, float] = (0.0, 1.0)) -> SettlingRecord:
    """The symmetric runs (module docstring), after probe cycles at the rated preset and
    preset 0 when `probe_stiffness`. Progress spans the fractions `progress`."""
    top = actuator.model.preset_max_rad
    low, high = progress
    probes: list[Sweep] = []
    if probe_stiffness:
        ctx.progress(low, "probing the unloaded stiffness at preset 0 and the rated preset")
        probes = probe(ctx, actuator, setup, schedule, (0.0, top))
    transfer = _Transfer(actuator, Compensation(actuator.model))
    runs = []
    for n, start in enumerate((top, -top)):
        ctx.progress(low + (high - low) * (0.3 + 0.35 * n),
                     f"settling: preset q2 {start:+.4g} -> 0 rad (maximum to minimum stiffness)")
        runs.append(_settling_run(actuator, transfer, schedule, start, 0.0))
    return SettlingRecord(tuple(runs), schedule.band_fraction * top, schedule.band_fraction,
                          tuple(probes))


def _settling_run(actuator: VsaActuator, transfer: _Transfer, schedule: SettlingSchedule,
                  start: float, target: float) -> SettlingRun:
    """Start preset, transfer to target and braking, exact target, and back."""
    band = schedule.band_fraction * abs(start - target)
    actuator.move_preset(start, schedule.preset_pace_rad_s, schedule.preset_move_min_s)
    actuator.wait(schedule.hold_s)
    trace, settling = transfer.run(target, band, schedule, brake_early=False)
    rows = np.array(trace)
    actuator.wait(schedule.hold_s)
    sign = math.copysign(1.0, target - start)
    overshoot = max(0.0, float(np.max(sign * (rows[:, 2] - target))))
    actuator.move_preset(target, schedule.preset_pace_rad_s, schedule.preset_move_min_s,
                         watch=False)
    actuator.wait(schedule.hold_s)
    return_time = _return(actuator, transfer, schedule, start, band)
    time = rows[:, 0] - rows[0, 0] + actuator.ctx.cycle_period_s
    return SettlingRun(start, target, time, rows[:, 2], settling, overshoot,
                       float(np.max(np.abs(rows[:, 3]))), return_time)


def _return(actuator: VsaActuator, transfer: _Transfer, schedule: SettlingSchedule,
            start: float, band: float) -> float:
    """Back to the start preset at maximum activation, braking early, the loop finishing;
    the time (s) until q2 is within the band of the start preset."""
    began = actuator.ctx.time_s
    transfer.run(start, band, schedule, brake_early=True)
    actuator.move_preset(start, schedule.preset_pace_rad_s, schedule.preset_move_min_s,
                         watch=False)
    actuator.phase = Phase.HOLD
    for _ in range(actuator.cycles(schedule.hold_s + schedule.brake_max_s)):
        if abs(actuator.th2_rad - start) <= band:
            break
        actuator.cycle()
    return actuator.ctx.time_s - began

