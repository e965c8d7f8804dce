"""stiffness-settling: maximum to minimum stiffness and back at maximum motor activation, from
symmetric presets; settling time and stiffness velocity (paper Sec. V-C, Fig. 14).

Schedule, band and analysis: procedures.vsa.settling. The unloaded stiffnesses at the rated
preset and at preset 0 that the stiffness velocity needs are probed with a small torque cycle
each and the spring model fitted to both. The symmetric runs should take the same time (paper:
the settling does not depend on the initial configuration); their relative difference has a 5 %
limit.
"""

from __future__ import annotations

from collections.abc import Mapping

from procedures.base import Measurement, NodeRole, Procedure, RunContext
from procedures.reporting import ReportSection
from procedures.vsa.actuator import VSA_NODES
from procedures.vsa.dut import VsaDutDescription
from procedures.vsa.dut_check import DutMismatchError
from procedures.vsa.mismatch import end_on_mismatch
from procedures.vsa.report_settling import settling_sections
from procedures.vsa.settling import (
    SettlingResult,
    SettlingSchedule,
    probed_unloaded,
    run_settling,
)
from procedures.vsa.setup import ActuatorParameters, VsaSetup, setup_of, start_actuator

SETTLING_MEASUREMENTS = (
    Measurement("settling_time", "s",
                description="T_sigma, maximum to minimum stiffness (mean of symmetric runs)"),
    Measurement("stiffness_velocity", "N m/(rad s)",
                description="(sigma-bar_M - sigma_min) / T_sigma"),
    Measurement("settling_asymmetry", "", high=0.05,
                description="|T(+) - T(-)| / T_sigma of the symmetric runs"),
)
"""The measurements of the settling test (also taken by vsa-datasheet)."""


class StiffnessSettlingParameters(ActuatorParameters, SettlingSchedule):
    """The loop and analysis (ActuatorParameters) and the schedule (SettlingSchedule)."""


def measure_settling(ctx: RunContext, result: SettlingResult) -> None:
    """Take the settling measurements and store the runs' figures."""
    ctx.measure("settling_time", result.settling_time_s)
    ctx.measure("stiffness_velocity", result.stiffness_velocity)
    ctx.measure("settling_asymmetry", result.asymmetry)
    ctx.fit("settling_runs", [{"start_rad": r.start_rad, "target_rad": r.target_rad,
                               "settling_time_s": r.settling_time_s,
                               "overshoot_rad": r.overshoot_rad,
                               "link_excursion_rad": r.link_excursion_rad,
                               "return_time_s": r.return_time_s} for r in result.runs])


class StiffnessSettling(Procedure):
    """Settling time and stiffness velocity at maximum activation, symmetric presets."""

    parameters = StiffnessSettlingParameters
    drive_feedback = frozenset()  # the motors' positions only
    measurements = (
        Measurement("sigma_max_unloaded", "N m/rad",
                    description="stiffness at zero load, rated preset (probe fit)"),
        Measurement("sigma_min_unloaded", "N m/rad",
                    description="stiffness at zero load, preset 0 (probe fit)"),
        *SETTLING_MEASUREMENTS,
    )

    @classmethod
    def required_nodes(cls, params: object) -> Mapping[str, NodeRole]:
        """Both motors, the link encoder and the clamp torque sensor."""
        return VSA_NODES

    def __init__(self) -> None:
        self.result: SettlingResult | None = None

    def prepare(self, params: StiffnessSettlingParameters, dut: VsaDutDescription) -> None:
        """The probe amplitudes within the described test load."""
        setup = VsaSetup(dut, params)
        setup.check_within_load(params.probe_torque_nm, "probe_torque_nm")
        setup.check_within_load(params.load_check_torque_nm, "load_check_torque_nm")

    def run(self, ctx: RunContext) -> None:
        """Probes, symmetric runs, park (see the module docstring)."""
        p: StiffnessSettlingParameters = ctx.params
        setup = setup_of(ctx)
        actuator = start_actuator(ctx, setup)
        try:
            record = run_settling(ctx, actuator, setup, p, probe_stiffness=True,
                                  progress=(0.0, 0.9))
            actuator.park(p.preset_pace_rad_s, p.preset_move_min_s)
        except DutMismatchError as mismatch:
            end_on_mismatch(ctx, self, actuator, mismatch, p.preset_pace_rad_s,
                            p.preset_move_min_s)
            return
        actuator.disable()
        ctx.progress(0.95, "analysis")
        fit, unloaded = probed_unloaded(list(record.probes), setup, ctx.cycle_period_s)
        self.result = record.result(unloaded, f"probes of ±{p.probe_torque_nm:g} N m", fit)
        ctx.fit("probe_spring_model", fit)
        ctx.measure("sigma_max_unloaded", self.result.sigma_max_unloaded)
        ctx.measure("sigma_min_unloaded", self.result.sigma_min_unloaded)
        measure_settling(ctx, self.result)
        ctx.progress(1.0, "done")

    def report_sections(self) -> tuple[ReportSection, ...]:
        """Settling trajectories."""
        return () if self.result is None else settling_sections(self.result)
