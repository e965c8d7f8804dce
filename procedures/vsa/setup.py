"""What every VSA-HD procedure knows about the actuator under test, and how it starts.

The [dut] description (procedures.vsa.dut) gives the design: spring family and parameters with
the rated preset, gear ratios, motors, the test load. The procedure plans with the model of that
description (models.vsa) and measures everything else through the bus; where the actuator on
the bench may differ from its description it checks (procedures.vsa.dut_check). [procedure]
sets the loop, the analysis filter and the safety limit (ActuatorParameters); a VsaSetup is the
two together, what the procedure's steps and analysis take.
"""

from __future__ import annotations

from dataclasses import dataclass

from pydantic import Field

from models import vsa
from procedures.base import ProcedureParameters, RunContext
from procedures.vsa.actuator import VsaActuator
from procedures.vsa.dut import VsaDutDescription
from procedures.vsa.dut_check import SpringMonitor
from procedures.vsa.dynamics import GaussianFilter, LinkLoadModel
from protocols.errors import BadInputError


class ActuatorParameters(ProcedureParameters):
    """The position loop, the safety limit of the link and the analysis filter."""

    loop_bandwidth_hz: float = Field(70.0, ge=5.0, le=150.0)
    """Crossover of the position loops (procedures.vsa.position_loop)."""
    link_limit_rad: float = Field(1.9, gt=0.0, le=3.1)
    """Largest |link angle| before the run aborts (the hard stops sit at 2 rad)."""
    filter_width_s: float = Field(0.02, ge=0.002, le=0.2)
    """Standard deviation of the analysis filter (procedures.vsa.dynamics)."""
    gravity_moment_tolerance: float = Field(0.01, gt=0.0, le=0.5)
    """Largest relative difference of the gravity moment motor 1 holds from the described
    test load's, through the described gear ratio (procedures.vsa.dut_check)."""
    spring_torque_band_nm: float = Field(0.005, gt=0.0, le=0.1)
    spring_torque_fraction: float = Field(0.5, gt=0.0, le=5.0)
    """Motor 2 may differ from what the described springs need by the band (N m at the shaft:
    friction, the loop) plus this fraction of it before a preset move or sweep stops."""
    preset_link_band_rad: float = Field(0.1, gt=0.0, le=1.0)
    """Largest |link angle| while the preset moves (the plan holds the link at 0)."""
    estimate_tolerance: float = Field(0.02, gt=0.0, le=1.0)
    """Two estimates of one quantity (procedures.vsa.consistency) may differ by this,
    relative, beyond their 95 % intervals before the run fails."""
    gear_ratio_tolerance: float = Field(0.005, gt=0.0, le=0.5)
    """Largest relative difference of the measured motor-to-link ratio from the described."""


class LoadTooSmallError(BadInputError):
    """A sweep amplitude at or beyond what the described test load can put on the link."""


@dataclass(frozen=True)
class VsaSetup:
    """The actuator as described ([dut]) with the procedure's settings ([procedure])."""

    dut: VsaDutDescription
    params: ActuatorParameters

    @property
    def spring_kind(self) -> str:
        """The described spring family."""
        return self.dut.spring_kind

    @property
    def filter_width_s(self) -> float:
        """Standard deviation of the analysis filter (s)."""
        return self.params.filter_width_s

    def nominal(self) -> vsa.VsaParams:
        """The described actuator (models.vsa record)."""
        return self.dut.to_model()

    def link_load(self, mass_hung: bool = True) -> LinkLoadModel:
        """The test load as described, with or without the test mass."""
        return self.dut.link_load(mass_hung)

    @property
    def load_uncertainty(self) -> float:
        """Relative standard uncertainty of the described gravity moment (95 % / 1.96)."""
        return self.dut.link.gravity_moment_uncertainty / 1.96

    def analysis_filter(self, cycle_period_s: float) -> GaussianFilter:
        """The analysis filter at the bench's cycle period (s)."""
        return GaussianFilter(self.params.filter_width_s, cycle_period_s)

    def check_within_load(self, torque_nm: float, name: str) -> None:
        """LoadTooSmallError unless a sweep amplitude `torque_nm` (N m) stays below the
        gravity moment of the described test load (the link cannot be loaded beyond it)."""
        moment = self.link_load().load.gravity_moment_nm()
        if not torque_nm < moment:
            raise LoadTooSmallError(f"'procedure.{name}' = {torque_nm:g} N m must be below the "
                                    f"test load's {moment:.4g} N m (dut.link: test mass x arm "
                                    "x g, and the bar)")


def setup_of(ctx: RunContext) -> VsaSetup:
    """The run's VsaSetup: its [dut] description and its [procedure] parameters."""
    if not isinstance(ctx.dut, VsaDutDescription):
        raise BadInputError(f"this procedure needs the vsa-hd bench's [dut] description, not "
                            f"{type(ctx.dut).__name__}")
    return VsaSetup(ctx.dut, ctx.params)


def start_actuator(ctx: RunContext, setup: VsaSetup) -> VsaActuator:
    """Both drives enabled in CST under the position loop, holding where they are."""
    params = setup.params
    model = setup.nominal()
    monitor = SpringMonitor(model, setup.spring_kind, params.spring_torque_band_nm,
                            params.spring_torque_fraction)
    actuator = VsaActuator(ctx, model, setup.link_load().inertia_kg_m2,
                           params.loop_bandwidth_hz, params.link_limit_rad, monitor,
                           params.preset_link_band_rad)
    actuator.enable()
    return actuator
