"""torque-deformation: torque-deflection and stiffness-vs-torque curves of the VSA-HD per
stiffness preset, the spring-model fit and the preset repeatability (paper Fig. 11-13).

Schedule and analysis: procedures.vsa.deformation. The stiffness at zero load of the rated
preset and of preset 0 are the datasheet's sigma_max_unloaded and sigma_min_unloaded.
Repeatability limits are the paper's (Sec. V-B: max below 1 %, mean 0.05 %), or what the
motor's encoder and loop resolve where the rated preset range makes those finer
(procedures.vsa.deformation).
"""

from __future__ import annotations

from collections.abc import Mapping

from procedures.base import Measurement, NodeRole, Procedure, RunContext
from procedures.reporting import ReportSection
from procedures.vsa.actuator import VSA_NODES
from procedures.vsa.consistency import fit_against_local
from procedures.vsa.deformation import DeformationResult, SweepSchedule, analyse, run_schedule
from procedures.vsa.dut import VsaDutDescription
from procedures.vsa.dut_check import DutMismatchError
from procedures.vsa.mismatch import end_on_mismatch
from procedures.vsa.report_deformation import deformation_sections
from procedures.vsa.setup import ActuatorParameters, VsaSetup, setup_of, start_actuator

DEFORMATION_MEASUREMENTS = (
    Measurement("sigma_max_unloaded", "N m/rad",
                description="stiffness at zero load, rated preset (fitted spring model)"),
    Measurement("sigma_min_unloaded", "N m/rad",
                description="stiffness at zero load, preset 0 (fitted spring model)"),
    Measurement("preset_max_relative_error", "", high=0.01,
                description="largest |q2 - preset| / rated preset during the sweeps (limit: "
                            "1 %, or 20 motor-2 increments where that is coarser)"),
    Measurement("preset_mean_relative_error", "", high=0.0005,
                description="mean |q2 - preset| / rated preset during the sweeps (limit: "
                            "0.05 %, or 4 motor-2 increments where that is coarser)"),
    Measurement("spring_fit_rms_nm", "N m", high=0.05,
                description="residual RMS of the spring-model fit (filtered link balance)"),
)
"""The measurements of the torque-deformation test (also taken by vsa-datasheet)."""


class TorqueDeformationParameters(ActuatorParameters, SweepSchedule):
    """The loop and analysis (ActuatorParameters) and the schedule (SweepSchedule)."""


def measure_deformation(ctx: RunContext, result: DeformationResult, tolerance: float) -> None:
    """Take the torque-deformation measurements (the unloaded stiffness with its 95 %
    interval) and store the spring fit; fail the run where the fitted model and the
    model-free local fits disagree beyond `tolerance` (relative)."""
    for name, preset in (("sigma_max_unloaded", result.at(result.preset_max_rad)),
                         ("sigma_min_unloaded", result.at(0.0))):
        ctx.measure(name, preset.unloaded_nm_per_rad, preset.unloaded_ci95_nm_per_rad)
    rep = result.repeatability
    ctx.measure("preset_max_relative_error", rep.max_relative_error, limits=(None, rep.limits[0]))
    ctx.measure("preset_mean_relative_error", rep.mean_relative_error,
                limits=(None, rep.limits[1]))
    ctx.measure("spring_fit_rms_nm", result.fit.residual_rms_nm)
    ctx.fit("spring_model", result.fit)
    ctx.fit("preset_repeatability", result.repeatability)
    ctx.fit("unloaded_stiffness", {
        f"{p.preset_rad:.6g}": {"fitted_nm_per_rad": p.unloaded_nm_per_rad,
                                "fitted_ci95_nm_per_rad": p.unloaded_ci95_nm_per_rad,
                                "local_fit": p.local} for p in result.presets})
    disagreement = fit_against_local(result.presets, tolerance)
    if disagreement is not None:
        ctx.fail(disagreement)


class TorqueDeformation(Procedure):
    """Quasi-static torque cycles of the loaded link per preset; curves, fit, repeatability."""

    parameters = TorqueDeformationParameters
    drive_feedback = frozenset()  # the motors' positions only
    measurements = DEFORMATION_MEASUREMENTS

    @classmethod
    def required_nodes(cls, params: object) -> Mapping[str, NodeRole]:
        """Both motors, the link encoder and the clamp torque sensor."""
        return VSA_NODES

    def __init__(self) -> None:
        self.result: DeformationResult | None = None

    def prepare(self, params: TorqueDeformationParameters, dut: VsaDutDescription) -> None:
        """The sweep amplitude within the described test load."""
        VsaSetup(dut, params).check_within_load(params.torque_amplitude_nm,
                                                "torque_amplitude_nm")

    def run(self, ctx: RunContext) -> None:
        """Schedule, park, analysis (see the module docstring)."""
        p: TorqueDeformationParameters = ctx.params
        setup = setup_of(ctx)
        actuator = start_actuator(ctx, setup)
        try:
            sweeps = run_schedule(ctx, actuator, setup, p, progress=(0.0, 0.9))
            actuator.park(p.preset_pace_rad_s, p.preset_move_min_s)
        except DutMismatchError as mismatch:
            end_on_mismatch(ctx, self, actuator, mismatch, p.preset_pace_rad_s,
                            p.preset_move_min_s)
            return
        actuator.disable()
        ctx.progress(0.95, "analysis")
        self.result = analyse(sweeps, setup, p, ctx.cycle_period_s)
        measure_deformation(ctx, self.result, p.estimate_tolerance)
        ctx.progress(1.0, "done")

    def report_sections(self) -> tuple[ReportSection, ...]:
        """Torque-deflection family, stiffness vs load, the spring fit."""
        return () if self.result is None else deformation_sections(self.result)
