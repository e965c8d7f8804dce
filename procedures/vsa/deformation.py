"""Torque-deformation test of the VSA-HD (paper Sec. V-B, Fig. 11-13): schedule and analysis.

Schedule: with the test mass hung, the preset list (fractions of the rated preset) is visited
`approaches` times, ascending and descending in turn, so every preset is approached from both
sides; at each visit motor 2 moves to the preset (motor 1 compensating, link held at 0),
settles, and motor 1 runs one quasi-static torque cycle (procedures.vsa.paths.sweep_plan).
The first sweep, at preset 0, checks the gravity moment against the described test load before
any preset is preloaded; preset moves and sweeps run under the spring monitor
(procedures.vsa.dut_check).

Analysis: every sweep is filtered (procedures.vsa.dynamics); the deflection is the link angle
from the output encoder minus the described model's exact unloaded link angle at the measured
motor angles, the torque the known load's (gravity less inertia, filtered). Over all presets
the spring model is fitted (procedures.vsa.spring_fit). Per preset, the stiffness at zero
load and the stiffness-vs-torque curve are the fitted model's (with 95 % intervals by the
delta method); beside them, as the model-free cross-check (procedures.vsa.consistency), local
polynomial fits (procedures.vsa.stiffness), within a torque window that at zero load is
narrowed to where the fitted stiffness changes by at most a quarter (`local_window`: the sinh
element at preset 0 doubles its stiffness within a few hundredths of a N m). Both evaluate
their curve on the raw samples inside the filter, so neither is smeared where the stiffness
changes steeply. Preset repeatability: the largest and the mean |q2 - preset| over every sample
of every sweep, relative to the rated preset, judged by the paper's limits (1 %, 0.05 %) or,
where those are finer than the hardware resolves, by `preset_error_floor_increments` of motor
2 (the increment learned from the recorded q2).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydantic import Field, field_validator

from models import vsa
from procedures.base import ProcedureParameters, RunContext
from procedures.vsa.actuator import Phase, VsaActuator
from procedures.vsa.dynamics import FilteredSweep, filter_sweep
from procedures.vsa.mismatch import check_gravity_moment
from procedures.vsa.paths import sweep_plan
from procedures.vsa.setup import VsaSetup
from procedures.vsa.spring_fit import SpringModelFit, fit_sweeps
from procedures.vsa.stiffness import LocalStiffness, local_stiffness, stiffness_curve

CURVE_POINTS = 41
"""Torques at which each preset's stiffness curve is evaluated."""


class SweepSchedule(ProcedureParameters):
    """Torque-deformation schedule (torques of the load on the link, N m; paces rad/s)."""

    preset_fractions: tuple[float, ...] = (0.0, 0.8, 0.95, 1.0)
    """Presets as fractions of the rated preset; must include 0 and 1 (the datasheet's)."""
    approaches: int = Field(2, ge=1, le=10)
    torque_amplitude_nm: float = Field(4.0, gt=0.0, le=9.5)
    motor_pace_rad_s: float = Field(3.0, gt=0.0, le=3.0)
    """Mean speed of motor 1's link-equivalent angle th1 / (N + 1) in a sweep."""
    link_pace_rad_s: float = Field(0.7, gt=0.0, le=3.0)
    """Mean link speed in a sweep."""
    preset_pace_rad_s: float = Field(150.0, gt=0.0, le=300.0)
    """Mean speed of th2 in a preset move (at least `preset_move_min_s`)."""
    preset_move_min_s: float = Field(0.2, gt=0.0, le=10.0)
    settle_s: float = Field(0.3, ge=0.0, le=10.0)
    zero_window_nm: float = Field(0.5, gt=0.0, le=5.0)
    """Torque window of the model-free local fit at zero load (cross-check)."""
    curve_window_nm: float = Field(0.4, gt=0.0, le=5.0)
    """Torque window of the model-free local fits along each stiffness curve."""
    preset_error_floor_increments: tuple[float, float] = (20.0, 4.0)
    """(max, mean) |q2 - preset| in motor-2 increments below which no repeatability limit
    goes: the paper's relative limits, on a small rated preset, ask for less than the motor's
    encoder and its loop resolve (1 % and 0.05 % of the sinh element's 1.05 rad are 44 and 2.2
    increments; the loop holds about 14 and 1.6 under the sweeps' load changes)."""

    @field_validator("preset_fractions")
    @classmethod
    def _includes_ends(cls, fractions: tuple[float, ...]) -> tuple[float, ...]:
        if 0.0 not in fractions or 1.0 not in fractions:
            raise ValueError("must include 0.0 and 1.0")
        if any(not 0.0 <= f <= 1.0 for f in fractions) or len(set(fractions)) < len(fractions):
            raise ValueError("fractions in [0, 1], each once")
        return fractions

    def visits(self, preset_max_rad: float) -> list[float]:
        """Presets (rad) in the order they are visited."""
        ordered = sorted(self.preset_fractions)
        visits: list[float] = []
        for n in range(self.approaches):
            visits += [f * preset_max_rad for f in (ordered if n % 2 == 0 else ordered[::-1])]
        return visits


@dataclass(frozen=True)
class Sweep:
    """One recorded torque cycle: preset (rad), visit number and its trace
    (procedures.vsa.actuator.TRACE_COLUMNS)."""

    preset_rad: float
    visit: int
    trace: np.ndarray


def run_sweep(actuator: VsaActuator, setup: VsaSetup, preset_rad: float,
              amplitude_nm: float, motor_pace_rad_s: float, link_pace_rad_s: float
              ) -> np.ndarray:
    """One torque cycle at the preset (rad) the actuator holds; returns its trace."""
    plan = sweep_plan(actuator.model, setup.link_load().load, preset_rad, amplitude_nm,
                      motor_pace_rad_s, link_pace_rad_s, actuator.ctx.cycle_period_s)
    with actuator.capture() as trace:
        actuator.follow(plan, Phase.SWEEP)
    return np.array(trace)


@dataclass(frozen=True)
class PresetVisit:
    """How a sweep reaches its preset and cycles the link there: preset pace (rad/s) and
    shortest move (s), settling wait (s), torque amplitude (N m), motor and link paces (rad/s)."""

    preset_pace_rad_s: float
    preset_move_min_s: float
    settle_s: float
    amplitude_nm: float
    motor_pace_rad_s: float
    link_pace_rad_s: float

    def sweep(self, actuator: VsaActuator, setup: VsaSetup, preset_rad: float,
              visit: int) -> Sweep:
        """Move to `preset_rad`, settle, run one torque cycle; the sweep as visit `visit`."""
        actuator.move_preset(preset_rad, self.preset_pace_rad_s, self.preset_move_min_s)
        actuator.wait(self.settle_s)
        return Sweep(preset_rad, visit, run_sweep(actuator, setup, preset_rad, self.amplitude_nm,
                                                  self.motor_pace_rad_s, self.link_pace_rad_s))


def preset_move(start_rad: float | None, target_rad: float) -> str:
    """A step label saying which way the stiffness preset q2 moves (rad)."""
    if start_rad is None:
        return f"preset q2 to {target_rad:.4g} rad"
    way = ("stiffer" if abs(target_rad) > abs(start_rad) else
           "softer" if abs(target_rad) < abs(start_rad) else "same stiffness")
    return f"preset q2 {start_rad:.4g} -> {target_rad:.4g} rad ({way})"


def run_schedule(ctx: RunContext, actuator: VsaActuator, setup: VsaSetup,
                 schedule: SweepSchedule, progress: tuple[float, float] = (0.0, 1.0)
                 ) -> list[Sweep]:
    """Run the schedule (module docstring); progress spans the fractions `progress`."""
    visits = schedule.visits(actuator.model.preset_max_rad)
    visit = PresetVisit(schedule.preset_pace_rad_s, schedule.preset_move_min_s,
                        schedule.settle_s, schedule.torque_amplitude_nm,
                        schedule.motor_pace_rad_s, schedule.link_pace_rad_s)
    sweeps = []
    for n, preset in enumerate(visits):
        low, high = progress
        ctx.progress(low + (high - low) * n / len(visits),
                     f"torque-deformation {n + 1}/{len(visits)}: "
                     + preset_move(visits[n - 1] if n else None, preset))
        sweeps.append(visit.sweep(actuator, setup, preset, n))
        if n == 0:  # preset 0, where nothing is preloaded yet: is the load the described one?
            check_gravity_moment(ctx, setup, sweeps[0].trace)
    return sweeps


@dataclass(frozen=True)
class PresetResult:
    """One preset's analysis (N m/rad): the fitted model's zero-load stiffness and its 95 %
    interval (low, high), the local fit's, both stiffness curves over `curve_torque_nm`
    (N m), and the filtered sweeps."""

    preset_rad: float
    unloaded_nm_per_rad: float
    unloaded_ci95_nm_per_rad: tuple[float, float]
    local: LocalStiffness
    curve_torque_nm: np.ndarray
    curve_fitted_nm_per_rad: np.ndarray
    curve_local_nm_per_rad: np.ndarray
    sweeps: tuple[FilteredSweep, ...]


@dataclass(frozen=True)
class Repeatability:
    """Preset repeatability: max and mean |q2 - preset| / rated preset over all samples, the
    motor-2 increment as th2 (rad, the resolution its encoder reports) and the limits (max,
    mean, relative) that judge them: the paper's, but never finer than `floor_increments`
    (max, mean) increments of motor 2."""

    max_relative_error: float
    mean_relative_error: float
    samples: int
    increment_rad: float
    limits: tuple[float, float]


@dataclass(frozen=True)
class DeformationResult:
    """Everything the torque-deformation analysis gives."""

    presets: tuple[PresetResult, ...]
    fit: SpringModelFit
    repeatability: Repeatability
    nominal: vsa.VsaParams
    """The nominal actuator the analysis used (its rated preset, its springs for the fit)."""

    @property
    def preset_max_rad(self) -> float:
        """The rated preset (rad)."""
        return self.nominal.preset_max_rad

    def at(self, preset_rad: float) -> PresetResult:
        """The result of the preset nearest to `preset_rad` (rad)."""
        return min(self.presets, key=lambda p: abs(p.preset_rad - preset_rad))


PAPER_REPEATABILITY = (0.01, 0.0005)
"""The paper's preset repeatability (Sec. V-B): max below 1 %, mean 0.05 % of the range."""


def resolution(values: np.ndarray) -> float:
    """The smallest step between distinct recorded values (their unit): the resolution of a
    quantised measurement, learned from what it reported (NaN with fewer than two values)."""
    distinct = np.unique(np.round(np.asarray(values, dtype=float), 12))
    steps = np.diff(distinct)
    steps = steps[steps > 1e-12]
    return float(steps.min()) if steps.size else math.nan


def repeatability(sweeps: Sequence[Sweep], preset_max_rad: float,
                  floor_increments: tuple[float, float]) -> Repeatability:
    """|q2 - preset| relative to the rated preset over every sample of every sweep, judged by
    the paper's limits or `floor_increments` (max, mean) of motor 2, whichever is coarser."""
    q2 = np.concatenate([s.trace[:, 2] for s in sweeps])
    errors = np.concatenate([np.abs(s.trace[:, 2] - s.preset_rad) for s in sweeps])
    errors /= preset_max_rad
    increment = resolution(q2)
    limits = tuple(max(paper, floor * increment / preset_max_rad) if math.isfinite(increment)
                   else paper for paper, floor in zip(PAPER_REPEATABILITY, floor_increments,
                                                      strict=True))
    return Repeatability(float(errors.max()), float(errors.mean()), int(errors.size),
                         increment, (limits[0], limits[1]))


LOCAL_STIFFNESS_CHANGE = 0.25
"""Largest relative change of the fitted stiffness within the zero-load local fit's window:
a cubic represents the torque-deflection curve there (the sinh element at preset 0 doubles
its stiffness within a few hundredths of a N m)."""


def local_window(model: vsa.VsaParams, preset_rad: float, widest_nm: float) -> float:
    """The torque window (N m, at most `widest_nm`) of the zero-load local fit at the preset
    (rad) within which the model's stiffness stays within LOCAL_STIFFNESS_CHANGE of its
    zero-load value."""
    torques = np.linspace(0.0, widest_nm, 101)[1:]
    with np.errstate(invalid="ignore", over="ignore"):
        change = np.maximum(*(np.abs(vsa.stiffness_at(model, preset_rad, sign * torques)
                                     / vsa.stiffness_at(model, preset_rad) - 1.0)
                              for sign in (1.0, -1.0)))
    beyond = np.flatnonzero(~(change <= LOCAL_STIFFNESS_CHANGE))
    return widest_nm if not beyond.size else float(torques[max(beyond[0] - 1, 0)])


def analyse(sweeps: Sequence[Sweep], setup: VsaSetup, schedule: SweepSchedule,
            cycle_period_s: float) -> DeformationResult:
    """Filter, fit and evaluate the recorded sweeps (module docstring)."""
    filt = setup.analysis_filter(cycle_period_s)
    nominal, load = setup.nominal(), setup.link_load()
    filtered = [filter_sweep(filt, load, nominal, s.preset_rad, s.trace[:, 1], s.trace[:, 2],
                             s.trace[:, 3]) for s in sweeps]
    stride = max(1, round(setup.filter_width_s / cycle_period_s))
    fit = fit_sweeps(filtered, filt, nominal, setup.spring_kind, stride, setup.load_uncertainty)
    fitted = fit.model(nominal)
    amplitude = schedule.torque_amplitude_nm
    torques = np.linspace(-amplitude, amplitude, CURVE_POINTS)
    presets = []
    for preset in sorted({s.preset_rad for s in sweeps}):
        own = tuple(f for f in filtered if f.preset_rad == preset)
        def unloaded_stiffness(model: vsa.VsaParams, _damping: float,
                               preset_rad: float = preset) -> float:
            return float(vsa.stiffness_at(model, preset_rad))

        unloaded, ci95 = fit.propagate(nominal, unloaded_stiffness)
        window = local_window(fitted, preset, schedule.zero_window_nm)
        presets.append(PresetResult(
            preset, unloaded, ci95, local_stiffness(own, filt, 0.0, window),
            torques, vsa.stiffness_at(fitted, preset, torques),
            stiffness_curve(own, filt, torques, schedule.curve_window_nm), own))
    return DeformationResult(tuple(presets), fit,
                             repeatability(sweeps, nominal.preset_max_rad,
                                           schedule.preset_error_floor_increments), nominal)
