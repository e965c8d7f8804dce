"""Parameters shared by the cable-robot procedures that plan (stiffness-modulation,
circle-tracking): the calibration file, the planner's margin, the safety settings and the
speed of moves between configurations."""

from __future__ import annotations

from dataclasses import dataclass

from pydantic import Field, FilePath

from models.cable_robot import CableRobotParams
from models.planning.limits import PlanningLimits
from procedures.base import ProcedureParameters
from procedures.cable.calibration import extension_uncertainty_m, planner_params
from procedures.cable.dut import CableRobotDutDescription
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
    extension_margin_mm: float = Field(5.0, ge=0.5, lt=50.0)
    """The planner keeps every spring this much further below its maximum extension than the
    model's uncertainty of an extension (`extension_uncertainty_m`: 5 mm on the described
    springs, the calibration's interval on calibrated ones): room for the end-effector's lag
    behind its equilibrium in moves and tracking, which the over-extension monitor sees as
    extension."""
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

    def robot(self, dut: CableRobotDutDescription) -> CableRobotParams:
        """The planner's robot: the described one ([dut]), or with the calibrated springs."""
        return planner_params(dut.to_model(), self.calibration_file)

    def planned_for(self) -> str:
        """The robot the plans are made for, as a refusal names it."""
        if self.calibration_file is None:
            return "the described robot ([dut])"
        return f"the springs calibrated in '{self.calibration_file}'"

    def planning_limits(self, dut: CableRobotDutDescription) -> PlanningLimits:
        """The planner's margins: `slack_margin_mm` above slack, `extension_margin_mm` and
        the model's uncertainty below the maximum extension."""
        return ExtensionLimits(extension_margin_m=self.slack_margin_mm * 1e-3,
                               max_extension_margin_m=self.extension_margin_mm * 1e-3
                               + self.extension_uncertainty_m(dut))

    def rig_settings(self, dut: CableRobotDutDescription) -> RigSettings:
        """The rig's guard and monitor settings; the monitor counts a cable as over-extended
        within the planner's model's uncertainty (extension_uncertainty_m) of the maximum,
        where the true extension may already be the maximum."""
        return RigSettings(self.guard_margin_mm * 1e-3, self.slack_extension_mm * 1e-3,
                           self.tracker_max_gap_s, self.extension_uncertainty_m(dut))

    def extension_uncertainty_m(self, dut: CableRobotDutDescription) -> float:
        """How far (m) a spring extension from the planner's model may be off: the widest
        calibrated rest-length half interval, or the description's rest-length tolerance."""
        return extension_uncertainty_m(dut, self.calibration_file)
