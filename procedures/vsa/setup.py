"""What every VSA-HD procedure is told about the actuator under test, and how it starts.

The operator knows the installed spring family and the rated preset (the actuator's design),
the test load (mass, arm, bar) and sets the loop; the procedure plans with the nominal model
of that design (models.vsa) and measures everything else through the bus. Tests that
change the plant's load or rated preset with --set tell the procedure the same.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Literal

from pydantic import Field

from models import vsa
from models.springs import SpringElement
from procedures.base import ProcedureParameters, RunContext
from procedures.vsa.actuator import VsaActuator
from procedures.vsa.dynamics import GaussianFilter, LinkLoadModel

_LOAD = vsa.LinkLoad()
_NOMINAL_SPRINGS: dict[str, tuple[SpringElement, float]] = {
    "four_bar": (vsa.FOUR_BAR_SPRING, vsa.VsaParams().preset_max_rad),
    "sinh": (vsa.SINH_SPRING, vsa.SINH_PRESET_MAX_RAD)}


class ActuatorParameters(ProcedureParameters):
    """The actuator under test, its test load, the position loop and the analysis filter."""

    spring_kind: Literal["four_bar", "sinh"] = "four_bar"
    preset_max_rad: float | None = Field(None, gt=0.0)
    """Rated maximum-stiffness preset th2 (rad); None: the nominal one of the spring kind."""
    test_mass_kg: float = Field(_LOAD.test_mass_kg, gt=0.0, le=20.0)
    mass_arm_m: float = Field(_LOAD.mass_arm_m, gt=0.0, le=1.0)
    bar_mass_kg: float = Field(_LOAD.bar_mass_kg, ge=0.0, le=5.0)
    bar_length_m: float = Field(_LOAD.bar_length_m, gt=0.0, le=1.0)
    hub_inertia_kg_m2: float = Field(2.0e-4, ge=0.0, le=0.1)
    """Output shaft, spline, flange and encoder gear (drawing value)."""
    loop_bandwidth_hz: float = Field(70.0, ge=5.0, le=150.0)
    """Crossover of the position loops (procedures.vsa.position_loop)."""
    link_limit_rad: float = Field(1.9, gt=0.0, le=3.1)
    """Largest |link angle| before the run aborts (the hard stops sit at 2 rad)."""
    filter_width_s: float = Field(0.02, ge=0.002, le=0.2)
    """Standard deviation of the analysis filter (procedures.vsa.dynamics)."""

    def nominal(self) -> vsa.VsaParams:
        """The nominal actuator: design springs of `spring_kind`, rated preset."""
        spring, preset = _NOMINAL_SPRINGS[self.spring_kind]
        return replace(vsa.VsaParams(), spring1=spring, spring2=spring,
                       preset_max_rad=self.preset_max_rad or preset)

    def link_load(self, mass_hung: bool = True) -> LinkLoadModel:
        """The test load as the procedure knows it, with or without the test mass."""
        load = replace(_LOAD, test_mass_kg=self.test_mass_kg, mass_arm_m=self.mass_arm_m,
                       bar_mass_kg=self.bar_mass_kg, bar_length_m=self.bar_length_m)
        return LinkLoadModel(load, self.hub_inertia_kg_m2, mass_hung)

    def check_within_load(self, torque_nm: float, name: str) -> None:
        """ValueError unless a sweep amplitude `torque_nm` (N m) stays below the gravity
        moment of the test load (the link cannot be loaded beyond it)."""
        moment = self.link_load().load.gravity_moment_nm()
        if not torque_nm < moment:
            raise ValueError(f"{name} {torque_nm:g} N m must be below the test load's "
                             f"{moment:.4g} N m (test mass x arm x g, and the bar)")

    def analysis_filter(self, cycle_period_s: float) -> GaussianFilter:
        """The analysis filter at the bench's cycle period (s)."""
        return GaussianFilter(self.filter_width_s, cycle_period_s)


def start_actuator(ctx: RunContext, params: ActuatorParameters) -> VsaActuator:
    """Both drives enabled in CST under the position loop, holding where they are."""
    actuator = VsaActuator(ctx, params.nominal(), params.link_load().inertia_kg_m2,
                           params.loop_bandwidth_hz, params.link_limit_rad)
    actuator.enable()
    return actuator
