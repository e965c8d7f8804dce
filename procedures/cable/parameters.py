"""Parameters shared by the cable-robot procedures that plan (stiffness-modulation,
circle-tracking): the calibration file, the planner's margin, the safety settings and the
speed of moves between configurations."""

from __future__ import annotations

from dataclasses import dataclass

from pydantic import Field, FilePath

from models.cable_robot import CableRobotParams
from models.planning.limits import PlanningLimits
from procedures.base import ProcedureParameters
from procedures.cable.calibration import planner_params
from procedures.cable.rig import RigSettings


@dataclass(frozen=True)
class ExtensionLimits(PlanningLimits):
    """Planning limits keeping springs `extension_margin_m` above slack and
    `max_extension_margin_m` below their maximum extension (m)."""

    max_extension_margin_m: float = 0.002

    def extension_range_m(self, p: CableRobotParams) -> tuple[float, float]:
        """Planned spring extension interval (m)."""
        return self.extension_margin_m, p.max_spring_extension_m - self.max_extension_margin_m


class CablePlanningParameters(ProcedureParameters):
    """Model, planner margin (mm), safety (mm, s) and move speed (mm/s) of a planning run."""

    calibration_file: FilePath | None = None
    """A spring-calibration file; None plans with the nominal springs."""
    slack_margin_mm: float = Field(2.0, ge=0.5, lt=50.0)
    """The planner keeps every spring extended by at least this."""
    extension_margin_mm: float = Field(8.0, ge=0.5, lt=50.0)
    """The planner keeps every spring this far below its maximum extension: room for the
    difference between model and robot and for the tracking error, which the over-extension
    monitor sees as extension."""
    guard_margin_mm: float = Field(1.0, ge=0.0, lt=50.0)
    """No command whose predicted extension is this close to slack or the maximum is sent."""
    slack_extension_mm: float = Field(-5.0, ge=-50.0, lt=50.0)
    """A measured extension (model, measured sliders, tracked pose) at or below this counts
    as a slack cable and aborts; below 0 by the model's uncertainty (rest lengths within a
    few mm of nominal, the end-effector within a friction dead band of its equilibrium)."""
    tracker_max_gap_s: float = Field(0.1, gt=0.0)
    move_speed_mm_s: float = Field(20.0, gt=0.0)
    """Peak slider speed of moves between configurations."""
    n_starts: int = Field(8, ge=1, le=200)
    """Optimiser starts per configuration."""

    @property
    def move_speed_m_s(self) -> float:
        """`move_speed_mm_s` in m/s."""
        return self.move_speed_mm_s * 1e-3

    def robot(self) -> CableRobotParams:
        """The planner's robot: nominal, or with the calibrated springs."""
        return planner_params(self.calibration_file)

    def planning_limits(self) -> PlanningLimits:
        """The planner's margins."""
        return ExtensionLimits(extension_margin_m=self.slack_margin_mm * 1e-3,
                               max_extension_margin_m=self.extension_margin_mm * 1e-3)

    def rig_settings(self) -> RigSettings:
        """The rig's guard and monitor settings."""
        return RigSettings(self.guard_margin_mm * 1e-3, self.slack_extension_mm * 1e-3,
                           self.tracker_max_gap_s)
