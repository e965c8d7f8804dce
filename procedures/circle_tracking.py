"""circle-tracking: soft against stiffness-maximising slider trajectories on a circle.

The paper's task (Sec. IV): a circle of `radius_mm` about `centre_mm`, counter-clockwise from
its leftmost point, `n_points` poses one every `dt_s`. Planned before the bus (`prepare`: a
circle no plan follows inside the limits is bad input), with the [dut] robot or the calibrated
one. Two plans (models.planning): the
soft one (base held at mid-travel, least tension with every spring extended by
`soft_extension_mm`) and the stiff one (maximum stiffness, eq. 10, warm-started point by point
under the slider speed limit `max_speed_mm_s` of eq. 11 and optionally an acceleration limit);
the raw per-point optimum (Fig. 7) is planned too, for comparison. All three are written to
`planned_trajectories.csv` in the run folder. Both the soft and the stiff plan are then
followed through the slider drives (CSP, linear between plan points) with the tracker as
ground truth; the errors (procedures.cable.tracking) are compared, and the margin is the
soft run's RMS error minus the stiff run's. Its limit is on the errors with each run's mean
removed, as the paper judges the runs: the constant offset comes from the model's errors
(geometry, springs), which calibration, not stiffness, takes away.
"""

from __future__ import annotations

import csv
import warnings
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from pydantic import Field

from models.cable_robot import CableRobotParams
from models.planning.objectives import MaxStiffness
from models.planning.paths import circle_path
from models.planning.trajectory import (
    InfeasiblePlanError,
    SliderTrajectory,
    plan_raw,
    plan_soft,
    plan_velocity_limited,
)
from procedures.base import Measurement, NodeRole, Procedure, RunContext
from procedures.cable import figures
from procedures.cable.dut import described_robot
from procedures.cable.parameters import CablePlanningParameters
from procedures.cable.rig import SLIDER_NODES, CableRig, FollowRecord, cable_nodes
from procedures.cable.tracking import TrackingErrors, tracking_errors
from procedures.reporting import ReportSection, ReportTable
from protocols.errors import BadInputError

TRAJECTORY_FILE = "planned_trajectories.csv"
RUNS = ("soft", "stiff")


class InfeasibleCircleError(BadInputError):
    """No plan follows the circle inside the limits (found before the bus)."""


class CircleTrackingParameters(CablePlanningParameters):
    """The circle (mm), its timing (s), the plans' limits (mm, mm/s, mm/s^2)."""

    radius_mm: float = Field(60.0, gt=0.0, le=150.0)
    centre_mm: tuple[float, float] = (0.0, 0.0)
    n_points: int = Field(360, ge=8, le=5000)
    dt_s: float = Field(0.1, gt=0.0, le=10.0)
    """Time between path points."""
    max_speed_mm_s: float = Field(20.0, gt=0.0)
    """Slider speed limit of the stiff plan (eq. 11)."""
    max_accel_mm_s2: float | None = Field(None, gt=0.0)
    soft_extension_mm: float = Field(20.0, gt=0.0, lt=100.0)
    settle_s: float = Field(2.0, ge=0.0)
    """Hold at the first point before each run."""

    @property
    def radius_m(self) -> float:
        """`radius_mm` in m."""
        return self.radius_mm * 1e-3

    @property
    def centre_m(self) -> NDArray[np.float64]:
        """`centre_mm` in m."""
        return np.asarray(self.centre_mm) * 1e-3

    @property
    def max_speed_m_s(self) -> float:
        """`max_speed_mm_s` in m/s."""
        return self.max_speed_mm_s * 1e-3

    @property
    def max_accel_m_s2(self) -> float | None:
        """`max_accel_mm_s2` in m/s^2 (None: no acceleration limit)."""
        return None if self.max_accel_mm_s2 is None else self.max_accel_mm_s2 * 1e-3

    @property
    def soft_extension_m(self) -> float:
        """`soft_extension_mm` in m."""
        return self.soft_extension_mm * 1e-3


def write_trajectories(path: Path, plans: dict[str, SliderTrajectory]) -> None:
    """The plans as CSV: plan, time (s), pose (mm), six sliders (mm), eigenvalues (N/mm)."""
    columns = ["plan", "time_s", "x_mm", "y_mm", *(f"{n}_mm" for n in SLIDER_NODES),
               "lambda_min_n_per_mm", "lambda_max_n_per_mm"]
    with path.open("w", newline="", encoding="utf-8") as file:
        writer = csv.writer(file)
        writer.writerow(columns)
        for name, plan in plans.items():
            for k in range(len(plan.times_s)):
                writer.writerow([name, f"{plan.times_s[k]:.6g}",
                                 *(f"{v:.6f}" for v in plan.poses_m[k] * 1e3),
                                 *(f"{v:.6f}" for v in plan.sliders_m[k] * 1e3),
                                 *(f"{v:.6g}" for v in plan.eigenvalues_n_per_m[k] * 1e-3)])


class CircleTracking(Procedure):
    """Plan soft and stiff, follow both with the sliders, compare tracker errors."""

    parameters = CircleTrackingParameters
    drive_feedback = frozenset()  # the sliders' positions only
    measurements = (
        *(Measurement(f"{kind}_error_{run}{suffix}", "mm",
                      description=f"{kind} tracking error of the {run} run{note}")
          for suffix, note in (("", ""), ("_offset_removed", ", mean error removed"))
          for run in RUNS for kind in ("rms", "max")),
        Measurement("tracking_margin_mm", "mm",
                    description="RMS error of the soft run minus that of the stiff run"),
        Measurement("tracking_margin_offset_removed_mm", "mm", low=0.0,
                    description="the same with each run's mean error removed: the stiff run "
                                "follows the circle's shape better (paper Sec. IV-C)"),
        Measurement("stiff_plan_min_stiffness_gain", "",
                    description="smallest lambda_min of the stiff plan over the soft plan's, "
                                "as planned (the planning model's, not measured: no limit)"),
    )

    @classmethod
    def required_nodes(cls, params: object) -> Mapping[str, NodeRole]:
        """The sliders and the tracker."""
        return cable_nodes(force_sensor=False, tracker=True)

    def __init__(self) -> None:
        self.robot = CableRobotParams()
        self.plans: dict[str, SliderTrajectory] = {}
        self.records: dict[str, FollowRecord] = {}
        self.errors: dict[str, TrackingErrors] = {}

    def prepare(self, params: CircleTrackingParameters, dut: object) -> None:
        """Plan soft, stiff and raw with the planner's robot before the bus; a circle no
        plan follows inside the limits is bad input (InfeasibleCircleError)."""
        described = described_robot(dut)
        self.robot = params.robot(described)
        path = circle_path(params.n_points, params.radius_m, params.centre_m)
        objective, limits = MaxStiffness(), params.planning_limits(described)
        circle = (f"the circle of radius {params.radius_mm:g} mm about {params.centre_mm} mm "
                  f"(planned for {params.planned_for()})")
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # the outcome is checked instead
            soft = plan_soft(self.robot, path, objective, dt_s=params.dt_s,
                             soft_extension_m=params.soft_extension_m, limits=limits)
            if not soft.converged.all():
                index = int(np.argmin(soft.converged))
                raise InfeasibleCircleError(
                    f"soft plan: point {index} of {circle} cannot be held with the base at "
                    "mid-travel inside the travel and extension limits")
            try:
                stiff = plan_velocity_limited(
                    self.robot, path, objective, dt_s=params.dt_s,
                    max_speed_m_s=params.max_speed_m_s, max_accel_m_s2=params.max_accel_m_s2,
                    n_starts=params.n_starts, limits=limits)
            except InfeasiblePlanError as error:
                raise InfeasibleCircleError(
                    f"stiff plan: {circle} cannot be followed within the slider speed limit "
                    f"of {params.max_speed_mm_s:g} mm/s and the extension limits ({error})"
                    ) from None
            raw = plan_raw(self.robot, path, objective, dt_s=params.dt_s, limits=limits)
        self.plans = {"soft": soft, "stiff": stiff, "raw": raw}

    def run(self, ctx: RunContext) -> None:
        """Write the plans, follow soft then stiff, compare."""
        p: CircleTrackingParameters = ctx.params
        rig = CableRig(ctx, self.robot, p.rig_settings(described_robot(ctx.dut)), use_tracker=True)
        write_trajectories(ctx.output_path(TRAJECTORY_FILE), self.plans)
        ctx.progress(0.05, "planned")
        rig.enable()
        for n, run in enumerate(RUNS):
            plan = self.plans[run]
            start = 0.05 + 0.95 * n / len(RUNS)
            ctx.progress(start, f"{run}: to the start")
            rig.move_to(plan.sliders_m[0], p.move_speed_m_s)
            rig.hold(p.settle_s)

            def progress(fraction: float, start: float = start, run: str = run) -> None:
                ctx.progress(start + 0.95 / len(RUNS) * fraction, f"{run} run")

            record = rig.follow(plan.times_s, plan.sliders_m, plan.poses_m, progress)
            self.records[run] = record
            self.errors[run] = tracking_errors(record.frame_times_s, record.tracked_m,
                                               record.commanded_m)
            ctx.fit(f"tracking_{run}", self.errors[run])
        self._measure(ctx)
        ctx.progress(1.0, "done")

    def _measure(self, ctx: RunContext) -> None:
        for run, e in self.errors.items():
            ctx.measure(f"rms_error_{run}", e.rms_mm)
            ctx.measure(f"max_error_{run}", e.max_mm)
            ctx.measure(f"rms_error_{run}_offset_removed", e.rms_offset_removed_mm)
            ctx.measure(f"max_error_{run}_offset_removed", e.max_offset_removed_mm)
        soft, stiff = self.errors["soft"], self.errors["stiff"]
        ctx.measure("tracking_margin_mm", soft.rms_mm - stiff.rms_mm)
        ctx.measure("tracking_margin_offset_removed_mm",
                    soft.rms_offset_removed_mm - stiff.rms_offset_removed_mm)
        ctx.measure("stiff_plan_min_stiffness_gain",
                    float(np.min(self.plans["stiff"].eigenvalues_n_per_m[:, 0]
                                 / self.plans["soft"].eigenvalues_n_per_m[:, 0])))

    def report_sections(self) -> tuple[ReportSection, ...]:
        """Plans (raw vs velocity-limited vs soft), circles and the error table."""
        if not self.plans:
            return ()
        plan_figure = figures.slider_trajectories(
            [self.plans["raw"], self.plans["stiff"], self.plans["soft"]])
        stiff = self.plans["stiff"]
        plan_text = (f"stiff plan: peak slider speed {stiff.peak_speed_m_s() * 1e3:.1f} mm/s, "
                     f"all points feasible: {bool(stiff.feasible.all())}; raw plan peak "
                     f"speed {self.plans['raw'].peak_speed_m_s() * 1e3:.0f} mm/s; plans in "
                     f"{TRAJECTORY_FILE}")
        sections = [ReportSection("Planned slider trajectories", plan_text, (),
                                  (("slider positions: raw per-point optimum (dotted) against "
                                    "the velocity-limited stiff plan (solid) and the soft plan "
                                    "(dashed)", plan_figure),))]
        if self.records:
            rows = tuple((run, e.rms_mm, e.max_mm, e.rms_offset_removed_mm,
                          e.max_offset_removed_mm, e.offset_mm[0], e.offset_mm[1],
                          e.tracker_noise_mm, e.frames)
                         for run, e in self.errors.items())
            table = ReportTable(("run", "RMS (mm)", "max (mm)", "RMS, offset removed (mm)",
                                 "max, offset removed (mm)", "offset x (mm)",
                                 "offset y (mm)", "tracker noise taken out of the RMS (mm)",
                                 "tracker frames (count)"), rows)
            runs = [figures.TrackedRun(run, r.tracked_m, r.commanded_m)
                    for run, r in self.records.items()]
            views = [figures.ConfigurationView(
                f"{name} plan at the start", plan.l1_m[0], plan.l2_m[0], plan.poses_m[0],
                plan.stiffness_n_per_m[0]) for name, plan in self.plans.items()
                if name != "raw"]
            sections.append(ReportSection(
                "Circle tracking", "tracker frames against the commanded pose at their capture "
                "time; the RMS errors without the tracker's own noise (estimated from the "
                "frames' second differences, taken out in quadrature)", (table,),
                (("commanded against tracked circles and the error along the path",
                  figures.tracked_circles(runs)),
                 ("the two plans' configurations at the first point, stiffness ellipses to "
                  "scale", figures.configurations(self.robot, views, columns=2)))))
        return tuple(sections)
