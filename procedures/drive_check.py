"""drive-check: every drive of a bench to OPERATION ENABLED, a short CSP move, a CST push.

CSP: each drive follows a cosine position profile of `csp_move_rad` over `csp_move_s` and
holds for `settle_s`; the following error (set-point of a cycle minus the position the drive
reports after it) and the final position error are measured. CST: `cst_torque_nm` for
`cst_push_s`, then the opposite torque until the shaft stops; the acceleration is the slope
of a line fitted to the velocity of the push.
Measurements are the worst case over all drives.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field

from models.fits import fit_line, slope_interval95
from procedures.base import Measurement, Procedure, ProcedureParameters, RunContext
from procedures.reporting import ReportSection, new_figure
from protocols.cia402 import Mode, State


class DriveCheckParameters(ProcedureParameters):
    """Moves of the check (motor shaft, SI)."""

    csp_move_rad: float = Field(1.0, gt=0, le=100)
    csp_move_s: float = Field(0.2, gt=0, le=10)
    settle_s: float = Field(0.05, ge=0, le=10)
    cst_torque_nm: float = Field(0.01, gt=0, le=10)
    cst_push_s: float = Field(0.05, gt=0, le=10)
    max_brake_s: float = Field(0.2, gt=0, le=10)


class DriveCheck(Procedure):
    """Enable, CSP move, CST push and brake on every drive; following error and response."""

    parameters = DriveCheckParameters
    measurements = (
        Measurement("drives_enabled", "", low=1,
                    description="drives that reached OPERATION ENABLED"),
        Measurement("max_following_error_rad", "rad", high=0.05,
                    description="largest |set-point - actual| during the CSP move"),
        Measurement("csp_position_error_rad", "rad", high=0.005,
                    description="largest |target - actual| after settling"),
        Measurement("cst_acceleration_rad_s2", "rad/s^2", low=1.0,
                    description="smallest fitted acceleration under the CST push torque"),
        Measurement("cst_acceleration_rel_ci95", "", high=0.1,
                    description="largest 95 % half-interval of a fitted acceleration, "
                                "relative to it"),
    )

    def __init__(self) -> None:
        self._times_s: list[float] = []
        self._rows: list[dict[str, float]] = []

    def run(self, ctx: RunContext) -> None:
        """Enable, CSP, CST (see the module docstring)."""
        p: DriveCheckParameters = ctx.params
        for drive in ctx.drives.values():
            drive.set_mode(Mode.CSP)
            drive.enable()
        enabled = sum(d.state is State.OPERATION_ENABLED for d in ctx.drives.values())
        ctx.measure("drives_enabled", enabled)
        self._csp(ctx, p)
        self._cst(ctx, p)

    def _record(self, ctx: RunContext, targets: dict[str, float], torques: dict[str, float]
                ) -> None:
        signals: dict[str, float] = {}
        for name, drive in ctx.drives.items():
            target = targets.get(name, math.nan)
            signals |= {f"{name}_target_position_rad": target,
                        f"{name}_position_rad": drive.position_rad,
                        f"{name}_following_error_rad": target - drive.position_rad,
                        f"{name}_velocity_rad_s": drive.velocity_rad_s,
                        f"{name}_target_torque_nm": torques.get(name, math.nan),
                        f"{name}_torque_nm": drive.torque_nm}
        ctx.record(**signals)
        self._times_s.append(ctx.time_s)
        self._rows.append(signals)

    def report_sections(self) -> tuple[ReportSection, ...]:
        """Position against set-point, velocity and torque of every drive over the check."""
        if not self._rows:
            return ()
        figure = new_figure(figsize=(9, 9))
        axes = figure.subplots(4, 1, sharex=True)
        times = np.array(self._times_s)
        for name in {key.rsplit("_position_rad", 1)[0] for key in self._rows[0]
                     if key.endswith("_position_rad") and "target" not in key}:
            column = {key: np.array([row[key] for row in self._rows]) for key in self._rows[0]
                      if key.startswith(name + "_")}
            axes[0].plot(times, column[f"{name}_position_rad"], label=f"{name} actual")
            axes[0].plot(times, column[f"{name}_target_position_rad"], "--",
                         label=f"{name} CSP set-point")
            axes[1].plot(times, column[f"{name}_following_error_rad"], label=name)
            axes[2].plot(times, column[f"{name}_velocity_rad_s"], label=name)
            axes[3].plot(times, column[f"{name}_torque_nm"], label=f"{name} actual")
            axes[3].plot(times, column[f"{name}_target_torque_nm"], "--",
                         label=f"{name} CST target")
        limit = self.measurement("max_following_error_rad").high
        if limit is not None:
            for sign in (1.0, -1.0):
                axes[1].axhline(sign * limit, color="#b00020", linestyle=":", linewidth=1.2,
                                label="limit of max_following_error_rad" if sign > 0 else None)
        for ax, label in zip(axes, ("position (rad)", "following error (rad)",
                                    "velocity (rad/s)", "torque (N m)"), strict=True):
            ax.set_ylabel(label)
            ax.grid(True, alpha=0.3)
            ax.legend(loc="best", fontsize="small")
        axes[-1].set_xlabel("bench time (s)")
        return (ReportSection("Drive response", figures=(
            ("CSP cosine move with its following error against the limit it is judged by, "
             "then CST push and brake (motor shaft)", figure),)),)

    def _csp(self, ctx: RunContext, p: DriveCheckParameters) -> None:
        """Cosine move and hold; following error and final position error."""
        starts = {name: drive.position_rad for name, drive in ctx.drives.items()}
        move_cycles = max(1, round(p.csp_move_s / ctx.cycle_period_s))
        total = move_cycles + round(p.settle_s / ctx.cycle_period_s)
        worst_following = 0.0
        targets: dict[str, float] = {}
        for k in range(1, total + 1):
            phase = min(k / move_cycles, 1.0)
            offset = p.csp_move_rad * 0.5 * (1.0 - math.cos(math.pi * phase))
            for name, drive in ctx.drives.items():
                targets[name] = starts[name] + offset
                drive.set_target_position(targets[name])
            ctx.cycle()
            self._record(ctx, targets, {})
            worst_following = max(worst_following, *(abs(targets[n] - d.position_rad)
                                                     for n, d in ctx.drives.items()))
            ctx.progress(0.6 * k / total, "CSP move")
        ctx.measure("max_following_error_rad", worst_following)
        ctx.measure("csp_position_error_rad",
                    max(abs(targets[n] - d.position_rad) for n, d in ctx.drives.items()))

    def _cst(self, ctx: RunContext, p: DriveCheckParameters) -> None:
        """Push with constant torque, fit the velocity ramp, brake to standstill."""
        for drive in ctx.drives.values():
            drive.set_mode(Mode.CST)
        push_cycles = max(3, round(p.cst_push_s / ctx.cycle_period_s))
        times: list[float] = []
        velocities: dict[str, list[float]] = {name: [] for name in ctx.drives}
        torques = dict.fromkeys(ctx.drives, p.cst_torque_nm)
        for k in range(push_cycles):
            for drive in ctx.drives.values():
                drive.set_target_torque(p.cst_torque_nm)
            ctx.cycle()
            self._record(ctx, {}, torques)
            times.append(ctx.time_s)
            for name, drive in ctx.drives.items():
                velocities[name].append(drive.velocity_rad_s)
            ctx.progress(0.6 + 0.3 * (k + 1) / push_cycles, "CST push")
        fits = {name: fit_line(np.array(times[1:]), np.array(v[1:]))
                for name, v in velocities.items()}
        for name, fit in fits.items():
            ctx.fit(f"{name}_cst_velocity_ramp", fit)
        slowest = min(fits.values(), key=lambda f: f.slope)
        ctx.measure("cst_acceleration_rad_s2", slowest.slope, slope_interval95(slowest))
        ctx.measure("cst_acceleration_rel_ci95", max(
            (slope_interval95(f)[1] - f.slope) / abs(f.slope) if f.slope else math.inf
            for f in fits.values()))
        self._brake(ctx, p)

    def _brake(self, ctx: RunContext, p: DriveCheckParameters) -> None:
        """Opposite torque on each drive until its shaft no longer turns forward, then zero."""
        moving = set(ctx.drives)
        for _ in range(round(p.max_brake_s / ctx.cycle_period_s)):
            torques = {}
            for name, drive in ctx.drives.items():
                if name in moving and drive.velocity_rad_s <= 0.0:
                    moving.discard(name)
                torques[name] = -p.cst_torque_nm if name in moving else 0.0
                drive.set_target_torque(torques[name])
            ctx.cycle()
            self._record(ctx, {}, torques)
            if not moving:
                break
        ctx.progress(1.0, "done")
