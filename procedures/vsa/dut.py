"""[dut] of the vsa-hd bench: the VSA-HD as its description (drawings, datasheets) gives it.

This is what every VSA-HD procedure may assume before it measures: the spring family and its
parameters with the rated preset, the springs' torque rating, the gear ratios, the motors'
inertia and torque and speed limits, and the test load. The simulated plant takes the same keys
of [plant] from here unless [plant] gives them itself, so `--set dut.link.test_mass_kg=3.0`
describes a bench with another test mass (and simulates one), while
`--set plant.link.test_mass_kg=3.0` simulates a bench whose mass differs from its description:
the procedures must then measure the difference or fail saying so. Keys and units are those of
[plant] (sim.plants.vsa.params), but for the description's own tolerances, which no plant has
(`link.gravity_moment_uncertainty`); defaults are the nominal design of models.vsa.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, replace
from typing import Any, Literal, Self

from pydantic import BaseModel, ConfigDict, Field, model_validator

from models import vsa
from models.springs import FourBarSpring, SinhSpring, SpringElement
from procedures.vsa.dynamics import LinkLoadModel


class _Section(BaseModel):
    """Base of the [dut] tables: immutable, unknown keys are errors, numbers finite; a partial
    sub-table keeps the defaults of its own field."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    @model_validator(mode="before")
    @classmethod
    def _partial_tables(cls, data: Any) -> Any:
        if not isinstance(data, Mapping):
            return data
        filled = dict(data)
        for name, info in cls.model_fields.items():
            given = filled.get(name)
            if isinstance(info.default, BaseModel) and isinstance(given, Mapping):
                filled[name] = {**info.default.model_dump(), **given}
        return filled


class MotorDescription(_Section):
    """A prime mover at its shaft as its datasheet gives it (SI)."""

    rotor_inertia_kg_m2: float = Field(gt=0.0, le=1e-2)
    max_torque_nm: float = Field(gt=0.0, le=10.0)
    """Amplifier current limit as a torque: maximum activation."""
    stall_torque_nm: float = Field(gt=0.0, le=100.0)
    no_load_speed_rad_s: float = Field(gt=0.0, le=5000.0)

    def to_model(self) -> vsa.MotorParams:
        """The model's record of this motor (friction unknown: none)."""
        return vsa.MotorParams(**self.model_dump())


def _motor(motor: vsa.MotorParams) -> MotorDescription:
    return MotorDescription(**{name: value for name, value in asdict(motor).items()
                               if name in MotorDescription.model_fields})


class FourBarDescription(_Section):
    """Four-bar spring elements (both S1 and S2) and the rated preset."""

    torsion_rate_nm_per_rad: float = Field(vsa.FOUR_BAR_SPRING.torsion_rate_nm_per_rad, gt=0.0)
    crank_ratio: float = Field(vsa.FOUR_BAR_SPRING.crank_ratio, gt=0.0, lt=1.0)
    rocker_ratio: float = Field(vsa.FOUR_BAR_SPRING.rocker_ratio, gt=0.0, lt=1.0)
    preset_max_rad: float = Field(vsa.VsaParams().preset_max_rad, gt=0.0)
    """th2 (motor 2 after the first stage) of the rated maximum-stiffness preset."""

    @model_validator(mode="after")
    def _valid_element(self) -> Self:
        self.to_spring()
        return self

    def to_spring(self) -> FourBarSpring:
        """The model's spring element."""
        return FourBarSpring(self.torsion_rate_nm_per_rad, self.crank_ratio, self.rocker_ratio)


class SinhDescription(_Section):
    """Hyperbolic-sine spring elements tau = a sinh(b q) (both S1 and S2), rated preset."""

    torque_scale_nm: float = Field(vsa.SINH_SPRING.torque_scale_nm, gt=0.0)
    rate_per_rad: float = Field(vsa.SINH_SPRING.rate_per_rad, gt=0.0)
    max_deflection_rad: float = Field(vsa.SINH_SPRING.max_deflection_rad, gt=0.0, le=math.pi)
    preset_max_rad: float = Field(vsa.SINH_PRESET_MAX_RAD, gt=0.0)
    """th2 (motor 2 after the first stage) of the rated maximum-stiffness preset."""

    @model_validator(mode="after")
    def _valid_element(self) -> Self:
        self.to_spring()
        return self

    def to_spring(self) -> SinhSpring:
        """The model's spring element."""
        return SinhSpring(self.torque_scale_nm, self.rate_per_rad, self.max_deflection_rad)


_LOAD = vsa.LinkLoad()


class LinkDescription(_Section):
    """Output shaft, the aluminium bar (hanging down at q = 0), the test mass, hard stops."""

    hub_inertia_kg_m2: float = Field(2.0e-4, gt=0.0, le=0.1)
    """Shaft, HD1 spline, flange and encoder gear (drawing value)."""
    bar_mass_kg: float = Field(_LOAD.bar_mass_kg, ge=0.0, le=5.0)
    bar_length_m: float = Field(_LOAD.bar_length_m, gt=0.0, le=1.0)
    test_mass_kg: float = Field(_LOAD.test_mass_kg, gt=0.0, le=20.0)
    mass_arm_m: float = Field(_LOAD.mass_arm_m, gt=0.0, le=1.0)
    gravity_m_s2: float = Field(_LOAD.gravity_m_s2, gt=0.0, le=20.0)
    stop_rad: float = Field(2.0, gt=0.0, le=math.pi)
    """Rigid hard stops at +/- this link angle."""
    gravity_moment_uncertainty: float = Field(0.002, ge=0.0, le=0.2)
    """Relative 95 % uncertainty of the described gravity moment (mass, arm, bar, g): the
    torque reference of every loaded sweep."""

    def to_load(self) -> vsa.LinkLoad:
        """The model's record of the test load."""
        return vsa.LinkLoad(self.bar_mass_kg, self.bar_length_m, self.test_mass_kg,
                            self.mass_arm_m, self.gravity_m_s2)


_NOMINAL = vsa.VsaParams()


class VsaDutDescription(_Section):
    """The VSA-HD under test as described: gear ratios, springs, motors, test load (SI)."""

    harmonic_ratio: float = Field(_NOMINAL.harmonic_ratio, ge=2.0, le=500.0)
    stage_ratio: float = Field(_NOMINAL.stage_ratio, gt=0.0, le=20.0)
    spring_kind: Literal["four_bar", "sinh"] = "four_bar"
    four_bar: FourBarDescription = FourBarDescription()
    sinh: SinhDescription = SinhDescription()
    spring_torque_limit_nm: float = Field(40.0, gt=0.0, le=1000.0)
    """Over-extension rating of a spring element."""
    motor1: MotorDescription = _motor(vsa.MOTOR1)
    motor2: MotorDescription = _motor(vsa.MOTOR2)
    link: LinkDescription = LinkDescription()

    @model_validator(mode="after")
    def _preset_feasible(self) -> Self:
        model = self.to_model()
        try:
            held = vsa.equilibrium(model, 0.0, model.preset_max_rad).motor_torques_nm[1]
        except ValueError:
            raise ValueError(f"the rated preset {model.preset_max_rad} rad is beyond the "
                             "springs' travel") from None
        if abs(float(held)) > model.motor2.max_torque_nm:
            raise ValueError(f"motor 2 cannot hold the rated preset {model.preset_max_rad} rad")
        return self

    @property
    def spring(self) -> SpringElement:
        """The described spring element of `spring_kind`."""
        return (self.four_bar if self.spring_kind == "four_bar" else self.sinh).to_spring()

    @property
    def preset_max_rad(self) -> float:
        """The rated maximum-stiffness preset th2 of the installed family (rad)."""
        return (self.four_bar if self.spring_kind == "four_bar" else self.sinh).preset_max_rad

    @property
    def motor_to_link_ratio(self) -> float:
        """Motor-1 shaft turns per link turn with the springs still: stage x (N + 1)."""
        return self.stage_ratio * (self.harmonic_ratio + 1.0)

    def to_model(self) -> vsa.VsaParams:
        """The described actuator as the pure model's record (no friction, nominal damping)."""
        spring = self.spring
        return replace(_NOMINAL, spring1=spring, spring2=spring, motor1=self.motor1.to_model(),
                       motor2=self.motor2.to_model(), harmonic_ratio=self.harmonic_ratio,
                       stage_ratio=self.stage_ratio, preset_max_rad=self.preset_max_rad)

    def link_load(self, mass_hung: bool = True) -> LinkLoadModel:
        """The test load as described, with or without the test mass."""
        return LinkLoadModel(self.link.to_load(), self.link.hub_inertia_kg_m2, mass_hung)


TOLERANCE_KEYS = {"link": ("gravity_moment_uncertainty",)}
"""The description's tolerances: [dut] keys that are no [plant] keys."""


def plant_defaults(dut: VsaDutDescription) -> dict[str, Any]:
    """The [plant] keys that follow [dut]: every key of the description, same name, but the
    tolerances."""
    document = dut.model_dump(mode="json")
    for table, keys in TOLERANCE_KEYS.items():
        for key in keys:
            del document[table][key]
    return document
