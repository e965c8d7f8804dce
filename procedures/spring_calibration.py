"""spring-calibration: rate and rest length of each cable's spring with the in-line sensor.

The end-effector is clamped (prompt `clamp_end_effector`) at a pose read from the tracker (or
given as `clamp_position_mm`). For each cable i the force sensor is tared unloaded and mounted
(prompt `mount_force_sensor:i`); slider i1 alone steps the spring through `steps` extensions
from `extension_min_mm` to `extension_max_mm` (nominal model) and back down, and at each step
the force and the slider positions are averaged over `average_s` after `settle_s`. With the
end-effector fixed, the cable length rho = l_i1 + l_i2 + |p_i - x| (nominal geometry) moves
with l_i1 alone, and the line fit of force against rho gives the rate (N/mm) and rest length
(mm) with 95 % intervals (procedures.cable.spring_fit). The rest lengths are fitted in the
described geometry: their intervals carry the frame's vertex tolerance ([dut]
vertex_tolerance_m) and the clamp pose's uncertainty, which shift every length alike. The
result is written to the run folder as `calibration.json` (procedures.cable.calibration), which
stiffness-modulation and circle-tracking take as `calibration_file`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Self

import numpy as np
from numpy.typing import NDArray
from pydantic import Field, model_validator

from models.cable_robot import CableRobotParams, cable_lengths, l1_for_extensions
from procedures.base import Measurement, NodeRole, Procedure, ProcedureParameters, RunContext
from procedures.cable import figures
from procedures.cable.calibration import FILENAME, CalibratedSprings, triple
from procedures.cable.dut import CableRobotDutDescription, described_robot
from procedures.cable.rig import CableRig, RigSettings, cable_nodes
from procedures.cable.spring_fit import CableSpringFit, fit_spring
from procedures.reporting import ReportSection, ReportTable

CABLES = (1, 2, 3)


class SpringCalibrationParameters(ProcedureParameters):
    """Steps, timing and safety of the calibration (mm, mm/s, s)."""

    extension_min_mm: float = Field(10.0, gt=0.0, lt=100.0)
    extension_max_mm: float = Field(90.0, gt=0.0, lt=100.0)
    steps: int = Field(9, ge=3, le=50)
    """Set-points per pass (up, then down through all but the top one)."""
    move_speed_mm_s: float = Field(10.0, gt=0.0)
    settle_s: float = Field(0.5, ge=0.0)
    average_s: float = Field(0.5, gt=0.0)
    tare_s: float = Field(0.5, gt=0.0)
    clamp_position_mm: tuple[float, float] | None = None
    """Where the clamp holds the end-effector (mm); None: read it from the tracker."""
    pose_average_s: float = Field(0.5, gt=0.0)
    guard_margin_mm: float = Field(1.0, ge=0.0, lt=50.0)
    tracker_max_gap_s: float = Field(0.1, gt=0.0)

    @property
    def move_speed_m_s(self) -> float:
        """`move_speed_mm_s` in m/s."""
        return self.move_speed_mm_s * 1e-3

    @property
    def clamp_position_m(self) -> NDArray[np.float64] | None:
        """`clamp_position_mm` in m."""
        if self.clamp_position_mm is None:
            return None
        return np.asarray(self.clamp_position_mm, dtype=float) * 1e-3

    def rig_settings(self, dut: CableRobotDutDescription) -> RigSettings:
        """The rig's guard and monitor settings (SI); over-extension within the described
        rest-length tolerance of the maximum."""
        return RigSettings(self.guard_margin_mm * 1e-3, tracker_max_gap_s=self.tracker_max_gap_s,
                           over_extension_margin_m=dut.rest_length_tolerance_m)

    @model_validator(mode="after")
    def _range_ordered(self) -> Self:
        if not self.extension_min_mm < self.extension_max_mm:
            raise ValueError("extension_min_mm must be below extension_max_mm")
        return self


@dataclass(frozen=True)
class CalibrationStep:
    """One averaged step: cable, pass ("up"/"down"), set extension (mm), length rho (mm),
    force (N)."""

    cable: int
    direction: str
    set_extension_mm: float
    length_mm: float
    force_n: float


class SpringCalibration(Procedure):
    """Clamped end-effector, stepped spring extensions, line fit per cable."""

    parameters = SpringCalibrationParameters
    drive_feedback = frozenset()  # the sliders' positions only
    measurements = (
        *(Measurement(f"spring_rate_{i}", "N/mm", low=0.0,
                      description=f"fitted spring rate of cable {i}") for i in CABLES),
        *(Measurement(f"rest_length_{i}", "mm", low=0.0,
                      description=f"fitted rest length of cable {i} (nominal geometry)")
          for i in CABLES),
        Measurement("r_squared_min", "", low=0.999, description="worst R^2 of the line fits"),
        Measurement("hysteresis_max_n", "N", high=0.05,
                    description="largest up/down force difference at a set-point"),
        Measurement("spring_rate_rel_ci95_max", "", high=0.02,
                    description="widest 95 % half-interval of a rate, relative to the rate"),
    )

    @classmethod
    def required_nodes(cls, params: SpringCalibrationParameters) -> Mapping[str, NodeRole]:
        """The sliders, the force sensor, and the tracker unless the clamp position is given."""
        return cable_nodes(force_sensor=True, tracker=params.clamp_position_mm is None)

    def __init__(self) -> None:
        self.steps: list[CalibrationStep] = []
        self.fits: list[CableSpringFit] = []
        self.clamp_m: NDArray[np.float64] | None = None
        self.clamp_stderr_m = 0.0
        """Standard error of the clamp pose as the tracker saw it (m, the larger axis)."""
        self.nominal = CableRobotParams()
        self.vertex_tolerance_m = 0.0
        self.file_name = ""

    def run(self, ctx: RunContext) -> None:
        """Clamp, then every cable up and down, fits and the calibration file."""
        p: SpringCalibrationParameters = ctx.params
        dut = described_robot(ctx.dut)
        self.nominal, self.vertex_tolerance_m = dut.to_model(), dut.vertex_tolerance_m
        rig = CableRig(ctx, self.nominal, p.rig_settings(dut),
                       use_tracker=p.clamp_position_mm is None,
                       extra_signals=("cable", "set_extension_m"))
        rig.signals["cable"] = "none"  # which cable the sensor is in: a state, recorded as text
        rig.enable()
        clamp_m = self._clamp(ctx, rig, p)
        for n, cable in enumerate(CABLES):
            self._calibrate(ctx, rig, p, clamp_m, cable, n)
        ctx.prompt("release_end_effector", "Release the end-effector clamp.", hold=rig.cycle)
        rig.guard.clamp_m = None
        self._analyse(ctx)

    def _clamp(self, ctx: RunContext, rig: CableRig, p: SpringCalibrationParameters
               ) -> NDArray[np.float64]:
        """Clamp the end-effector; its pose (m)."""
        ctx.prompt("clamp_end_effector", "Clamp the end-effector where it stands.",
                   hold=rig.cycle)
        clamp_m = p.clamp_position_m
        if clamp_m is None:
            window = rig.hold(p.pose_average_s)
            clamp_m, self.clamp_stderr_m = window.pose_m, float(np.max(window.pose_stderr_m))
        self.clamp_m = rig.guard.clamp_m = clamp_m
        ctx.progress(0.02, "clamped")
        return clamp_m

    def _calibrate(self, ctx: RunContext, rig: CableRig, p: SpringCalibrationParameters,
                   clamp_m: NDArray[np.float64], cable: int, n: int) -> None:
        """Tare, mount, step slider `cable`1 up and down, return it, unmount."""
        i = cable - 1
        rig.signals.update(cable=f"cable {cable}", set_extension_m=math.nan)
        sensor = rig.force_sensor
        if sensor is not None:
            sensor.offset_n += rig.hold(p.tare_s).force_n
        ctx.prompt(f"mount_force_sensor:{cable}", f"Mount the force sensor in cable {cable}.",
                   hold=rig.cycle)
        start = rig.target_m.copy()
        up = np.linspace(p.extension_min_mm, p.extension_max_mm, p.steps)
        schedule = [("up", e) for e in up] + [("down", e) for e in up[-2::-1]]
        l1_at_rest = l1_for_extensions(self.nominal, start[3:], clamp_m, 0.0)[i]
        for k, (direction, extension_mm) in enumerate(schedule):
            extension_m = extension_mm * 1e-3
            target = start.copy()
            target[i] = l1_at_rest + extension_m
            rig.signals["set_extension_m"] = extension_m
            rig.move_to(target, p.move_speed_m_s)
            rig.hold(p.settle_s)
            window = rig.hold(p.average_s)
            length = cable_lengths(self.nominal, window.sliders_m[:3], window.sliders_m[3:],
                                   clamp_m)[i] * 1e3
            self.steps.append(CalibrationStep(cable, direction, float(extension_mm),
                                              float(length), window.force_n))
            ctx.progress(0.02 + 0.96 * (n + (k + 1) / len(schedule)) / len(CABLES),
                         f"cable {cable} {direction} {extension_mm:.0f} mm")
        rig.signals["set_extension_m"] = math.nan
        rig.move_to(start, p.move_speed_m_s)
        ctx.prompt("unmount_force_sensor", f"Remove the force sensor from cable {cable}.",
                   hold=rig.cycle)

    def _analyse(self, ctx: RunContext) -> None:
        for cable in CABLES:
            steps = [s for s in self.steps if s.cable == cable]
            up = {s.set_extension_mm: s.force_n for s in steps if s.direction == "up"}
            down = {s.set_extension_mm: s.force_n for s in steps if s.direction == "down"}
            fit = fit_spring(cable, [s.length_mm for s in steps], [s.force_n for s in steps],
                             [up[e] for e in down], list(down.values()),
                             self.length_uncertainty_mm())
            self.fits.append(fit)
            ctx.fit(f"spring_{cable}", fit)
            ctx.measure(f"spring_rate_{cable}", fit.spring_rate_n_per_mm,
                        fit.spring_rate_ci95_n_per_mm)
            ctx.measure(f"rest_length_{cable}", fit.rest_length_mm, fit.rest_length_ci95_mm)
        ctx.measure("r_squared_min", min(f.r_squared for f in self.fits))
        ctx.measure("hysteresis_max_n", max(f.hysteresis_n for f in self.fits))
        ctx.measure("spring_rate_rel_ci95_max", max(
            (f.spring_rate_ci95_n_per_mm[1] - f.spring_rate_n_per_mm) / f.spring_rate_n_per_mm
            for f in self.fits))
        calibration = CalibratedSprings(
            triple(f.spring_rate_n_per_mm for f in self.fits),
            tuple(f.spring_rate_ci95_n_per_mm for f in self.fits),
            triple(f.rest_length_mm for f in self.fits),
            tuple(f.rest_length_ci95_mm for f in self.fits))
        path = ctx.output_path(FILENAME)
        calibration.write(path)
        self.file_name = path.name
        ctx.progress(1.0, "done")

    def length_uncertainty_mm(self) -> float:
        """Standard uncertainty (mm) of a constant error of the computed cable lengths: the
        frame's vertices within the described tolerance (95 %) of their drawn positions, and
        the clamp pose's standard error from the tracker (procedures.cable.spring_fit)."""
        geometry = self.vertex_tolerance_m / 1.96
        return 1e3 * math.hypot(geometry, self.clamp_stderr_m)

    def report_sections(self) -> tuple[ReportSection, ...]:
        """Fit table and force-length plots of each cable."""
        if not self.fits or self.clamp_m is None:
            return ()
        rows = tuple((f"cable {f.cable}", f.spring_rate_n_per_mm,
                      f"{f.spring_rate_ci95_n_per_mm[0]:.5f} .. "
                      f"{f.spring_rate_ci95_n_per_mm[1]:.5f}",
                      f.rest_length_mm, f"{f.rest_length_ci95_mm[0]:.2f} .. "
                                        f"{f.rest_length_ci95_mm[1]:.2f}",
                      f.hysteresis_n, f.r_squared, f.samples) for f in self.fits)
        table = ReportTable(("spring", "rate (N/mm)", "rate 95 % interval (N/mm)",
                             "rest length (mm)", "rest length 95 % interval (mm)",
                             "hysteresis (N)", "R^2 (1)", "steps (count)"), rows)
        text = (f"End-effector clamped at ({self.clamp_m[0] * 1e3:.1f}, "
                f"{self.clamp_m[1] * 1e3:.1f}) mm; cable lengths from the nominal geometry. "
                f"Calibration file: {self.file_name or '(not written)'}.")
        figure = figures.calibration_fits(self.steps, self.fits)
        return (ReportSection("Spring calibration", text, (table,),
                              (("force against cable length, up and down passes, with the "
                                "fitted spring lines and their residuals", figure),)),)
