"""vsa-datasheet: the VSA-HD's Table I measured on the bench, next to the paper's row.

One run: the torque-deformation schedule (sigma-bar_M, sigma_min, spring fit, repeatability),
the symmetric stiffness-settling runs (T_sigma; sigma-dot from the torque-deformation
stiffnesses), the clamp test (tau_M, sigma_M) and the no-load speed run (omega), then the
actuator is parked and both drives disabled before the analysis. Schedules:
procedures.vsa.deformation, .settling and .limits; [procedure.torque_deformation],
[procedure.settling] and [procedure.limits] set them.
"""

from __future__ import annotations

from collections.abc import Mapping

from pydantic import Field

from procedures.base import Measurement, NodeRole, Procedure, RunContext
from procedures.reporting import ReportSection
from procedures.stiffness_settling import SETTLING_MEASUREMENTS, measure_settling
from procedures.torque_deformation import DEFORMATION_MEASUREMENTS, measure_deformation
from procedures.vsa.actuator import VSA_NODES
from procedures.vsa.consistency import gear_ratio_against_description, sweep_against_clamp
from procedures.vsa.deformation import DeformationResult, SweepSchedule, analyse, run_schedule
from procedures.vsa.dut import VsaDutDescription
from procedures.vsa.dut_check import DutMismatchError
from procedures.vsa.limits import (
    SPRING_CAP,
    ClampResult,
    LimitSchedule,
    SpeedResult,
    analyse_clamp,
    clamp_test,
    speed_test,
)
from procedures.vsa.mismatch import end_on_mismatch
from procedures.vsa.report_datasheet import datasheet_section, limit_sections
from procedures.vsa.report_deformation import deformation_sections
from procedures.vsa.report_settling import settling_sections
from procedures.vsa.settling import SettlingResult, SettlingSchedule, run_settling
from procedures.vsa.setup import ActuatorParameters, VsaSetup, setup_of, start_actuator

LIMIT_MEASUREMENTS = (
    Measurement("tau_max", "N m", description="largest output torque (clamp plateau)"),
    Measurement("sigma_max", "N m/rad", description="link stiffness at tau_max (clamp ramp)"),
    Measurement("omega_max", "rad/s", description="no-load link speed"),
)


class VsaDatasheetParameters(ActuatorParameters):
    """The loop and analysis, and the schedules of the three tests."""

    torque_deformation: SweepSchedule = Field(default_factory=SweepSchedule)
    settling: SettlingSchedule = Field(default_factory=SettlingSchedule)
    limits: LimitSchedule = Field(default_factory=LimitSchedule)


class VsaDatasheet(Procedure):
    """Table I of the VSA-HD: torque, stiffness, stiffness velocity and speed figures."""

    parameters = VsaDatasheetParameters
    drive_feedback = frozenset()  # the motors' positions only
    measurements = (*LIMIT_MEASUREMENTS, *DEFORMATION_MEASUREMENTS, *SETTLING_MEASUREMENTS)

    @classmethod
    def required_nodes(cls, params: object) -> Mapping[str, NodeRole]:
        """Both motors, the link encoder and the clamp torque sensor."""
        return VSA_NODES

    def __init__(self) -> None:
        self.deformation: DeformationResult | None = None
        self.settling: SettlingResult | None = None
        self.clamp: ClampResult | None = None
        self.speed: SpeedResult | None = None
        self.figures: dict[str, float] = {}

    def prepare(self, params: VsaDatasheetParameters, dut: VsaDutDescription) -> None:
        """The sweep amplitude within the described test load."""
        VsaSetup(dut, params).check_within_load(params.torque_deformation.torque_amplitude_nm,
                                                "torque_deformation.torque_amplitude_nm")

    def run(self, ctx: RunContext) -> None:
        """The tests, park, analysis (see the module docstring)."""
        p: VsaDatasheetParameters = ctx.params
        setup = setup_of(ctx)
        actuator = start_actuator(ctx, setup)
        try:
            sweeps = run_schedule(ctx, actuator, setup, p.torque_deformation,
                                  progress=(0.0, 0.6))
            settling = run_settling(ctx, actuator, setup, p.settling, probe_stiffness=False,
                                    progress=(0.6, 0.8))
            ctx.progress(0.8, "maximum torque test")
            clamp = clamp_test(ctx, actuator, p.limits, setup.dut.spring_torque_limit_nm)
            ctx.progress(0.88, "no-load speed")
            self.speed = speed_test(ctx, actuator, setup, p.limits)
            actuator.park(p.limits.preset_pace_rad_s, p.limits.preset_move_min_s)
        except DutMismatchError as mismatch:
            end_on_mismatch(ctx, self, actuator, mismatch, p.limits.preset_pace_rad_s,
                            p.limits.preset_move_min_s)
            return
        actuator.disable()
        ctx.progress(0.95, "analysis")
        self.deformation = analyse(sweeps, setup, p.torque_deformation, ctx.cycle_period_s)
        measure_deformation(ctx, self.deformation, p.estimate_tolerance)
        self.settling = settling.result(
            (self.deformation.at(self.deformation.preset_max_rad).unloaded_nm_per_rad,
             self.deformation.at(0.0).unloaded_nm_per_rad), "the torque-deformation run")
        measure_settling(ctx, self.settling)
        self.clamp = analyse_clamp(clamp, setup, self.deformation.fit.model(setup.nominal()),
                                   p.limits.clamp_sensor_uncertainty)
        self._measure_limits(ctx, setup)
        self.figures = {
            "sigma_max_unloaded": self.settling.sigma_max_unloaded,
            "sigma_min_unloaded": self.settling.sigma_min_unloaded,
            "stiffness_velocity": self.settling.stiffness_velocity,
            "omega_max": self.speed.omega_rad_s, "settling_time": self.settling.settling_time_s}
        if not clamp.spring_limited:
            self.figures.update(tau_max=clamp.tau_max_nm,
                                sigma_max=self.clamp.sigma_max_nm_per_rad)
        ctx.progress(1.0, "done")

    def _measure_limits(self, ctx: RunContext, setup: VsaSetup) -> None:
        """tau_M, sigma_M and omega, the clamp and speed fits, and the cross-checks of the
        sweeps against the clamp and of the gear ratio against the description."""
        assert self.clamp is not None and self.speed is not None and self.deformation
        clamp, speed, p = self.clamp, self.speed, setup.params
        if clamp.data.spring_limited:
            for name in ("tau_max", "sigma_max"):
                ctx.not_measured(name, "the described springs' rating binds before maximum "
                                       f"motor activation: the clamp ramps stopped at "
                                       f"{100 * SPRING_CAP:g} % of it")
        else:
            ctx.measure("tau_max", clamp.data.tau_max_nm)
            ctx.measure("sigma_max", clamp.sigma_max_nm_per_rad, clamp.sigma_max_ci95_nm_per_rad)
        ctx.measure("omega_max", speed.omega_rad_s, speed.omega_ci95_rad_s)
        ctx.fit("clamp_spring_model", clamp.fit)
        ctx.fit("sigma_max", {
            "value_nm_per_rad": clamp.sigma_max_nm_per_rad,
            "ci95_nm_per_rad": clamp.sigma_max_ci95_nm_per_rad,
            "positive_plateau": {"torque_nm": clamp.data.positive.torque_nm,
                                 "limited_by": clamp.data.positive.limited_by,
                                 "value_nm_per_rad": clamp.sigma_positive_nm_per_rad,
                                 "ci95_nm_per_rad": clamp.sigma_positive_ci95_nm_per_rad},
            "negative_plateau": {"torque_nm": clamp.data.negative.torque_nm,
                                 "limited_by": clamp.data.negative.limited_by,
                                 "value_nm_per_rad": clamp.sigma_negative_nm_per_rad,
                                 "ci95_nm_per_rad": clamp.sigma_negative_ci95_nm_per_rad}})
        ctx.fit("omega", {"value_rad_s": speed.omega_rad_s, "ci95_rad_s": speed.omega_ci95_rad_s})
        ctx.fit("motor_to_link_ratio", {"value": speed.gear_ratio,
                                        "ci95": speed.gear_ratio_ci95,
                                        "described": setup.dut.motor_to_link_ratio})
        for problem in (
                gear_ratio_against_description(speed.gear_ratio, speed.gear_ratio_ci95,
                                               setup.dut.motor_to_link_ratio,
                                               p.gear_ratio_tolerance),
                sweep_against_clamp(self.deformation.fit, clamp.fit, p.estimate_tolerance)):
            if problem is not None:
                ctx.fail(problem)

    def report_sections(self) -> tuple[ReportSection, ...]:
        """Table I against the paper, then each test's sections (what the run got to)."""
        sections: list[ReportSection] = []
        if self.figures:
            sections.append(datasheet_section(self.figures))
        if self.deformation is not None:
            sections += deformation_sections(self.deformation)
        if self.settling is not None:
            sections += settling_sections(self.settling)
        if self.clamp is not None and self.speed is not None and self.deformation is not None:
            sections += limit_sections(self.clamp, self.speed, self.deformation.nominal)
        return tuple(sections)
