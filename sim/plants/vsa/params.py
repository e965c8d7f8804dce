"""Configuration of the simulated VSA-HD ([plant] of the `vsa-hd` bench; SI units, validated).

Defaults are the nominal design of models.vsa (whose Table I figures are near the
paper's): springs, motors and gear ratios come from its records, so the numbers live once. A
partial sub-table (`--set plant.motor2.max_torque_nm=0.1`) keeps the other defaults of that
sub-table, even where motor 1 and motor 2 differ.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict
from typing import Any, Literal, Self

from pydantic import BaseModel, ConfigDict, Field, model_validator

from models import vsa
from models.springs import FourBarSpring, SinhSpring


class _Section(BaseModel):
    """Base of the [plant] tables: immutable, unknown keys are errors."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    @model_validator(mode="before")
    @classmethod
    def _partial_tables(cls, data: Any) -> Any:
        """Fill a partial sub-table from the default of its own field, not of its class."""
        if not isinstance(data, Mapping):
            return data
        filled = dict(data)
        for name, info in cls.model_fields.items():
            given = filled.get(name)
            if isinstance(info.default, BaseModel) and isinstance(given, Mapping):
                filled[name] = {**info.default.model_dump(), **given}
        return filled


class MotorConfig(_Section):
    """One prime mover at its shaft (fields of models.vsa.MotorParams)."""

    rotor_inertia_kg_m2: float = Field(gt=0.0, le=1e-2)  # rotor, pinion, wave generator
    max_torque_nm: float = Field(gt=0.0, le=10.0)  # amplifier current limit
    stall_torque_nm: float = Field(gt=0.0, le=100.0)  # supply-voltage line at rest
    no_load_speed_rad_s: float = Field(gt=0.0, le=5000.0)
    coulomb_friction_nm: float = Field(ge=0.0, le=1.0)  # bearings, first stage, harmonic drive
    viscous_friction_nm_s_per_rad: float = Field(ge=0.0, le=1.0)
    friction_speed_rad_s: float = Field(gt=0.0, le=100.0)  # Coulomb regularisation speed

    def to_model(self) -> vsa.MotorParams:
        """The model's record of this motor."""
        return vsa.MotorParams(**self.model_dump())


class FourBarConfig(_Section):
    """Four-bar spring elements (both S1 and S2) and their rated preset."""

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


class SinhConfig(_Section):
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


class LinkConfig(_Section):
    """Output shaft, the 200 mm aluminium bar (hanging down at q = 0), test mass, hard stops."""

    hub_inertia_kg_m2: float = Field(2.0e-4, gt=0.0)  # shaft, HD1 spline, flange, encoder gear
    bar_mass_kg: float = Field(_LOAD.bar_mass_kg, ge=0.0)  # 200 x 20 x 10 mm aluminium
    bar_length_m: float = Field(_LOAD.bar_length_m, gt=0.0)
    test_mass_kg: float = Field(_LOAD.test_mass_kg, ge=0.0)  # point mass
    mass_arm_m: float = Field(_LOAD.mass_arm_m, ge=0.0)
    gravity_m_s2: float = Field(_LOAD.gravity_m_s2, ge=0.0)
    test_mass_hung: bool = True  # at power-up
    stop_rad: float = Field(2.0, gt=0.0, le=math.pi)  # rigid hard stops at +/- this angle

    def to_load(self) -> vsa.LinkLoad:
        """The model's record of the test load."""
        return vsa.LinkLoad(self.bar_mass_kg, self.bar_length_m, self.test_mass_kg,
                            self.mass_arm_m, self.gravity_m_s2)


class OutputEncoderConfig(_Section):
    """HEDS-5540 (500 CPT, quadrature) on the output shaft behind a step-up gear.

    100:1 gives 200,000 counts per link turn (31.4 urad): a 1.8 mrad deflection is 57 counts,
    and 3.2 rad/s is a 25 kHz count rate, well inside the encoder's 100 kHz.
    """

    counts_per_rev: int = Field(2000, gt=0)
    gear_ratio: float = Field(100.0, gt=0.0)  # encoder turns per link turn
    noise_std_counts: float = Field(0.0, ge=0.0)  # vibration jitter before the count


class TorqueSensorConfig(_Section):
    """In-line torque sensor of the output clamp fixture."""

    resolution_nm: float = Field(1.0e-3, gt=0.0)
    noise_std_nm: float = Field(5.0e-3, ge=0.0)


_NOMINAL = vsa.VsaParams()


class VsaPlantParams(_Section):
    """Everything the simulated VSA-HD needs; `seed` makes the sensor noise repeatable."""

    harmonic_ratio: float = Field(_NOMINAL.harmonic_ratio, ge=2.0, le=500.0)
    stage_ratio: float = Field(_NOMINAL.stage_ratio, gt=0.0, le=20.0)
    spring_kind: Literal["four_bar", "sinh"] = "four_bar"
    four_bar: FourBarConfig = FourBarConfig()
    sinh: SinhConfig = SinhConfig()
    spring_torque_limit_nm: float = Field(40.0, gt=0.0)  # over-extension rating of a spring
    link_damping_nm_s_per_rad: float = Field(_NOMINAL.link_damping_nm_s_per_rad, ge=0.0)
    motor1: MotorConfig = MotorConfig(**asdict(vsa.MOTOR1))
    motor2: MotorConfig = MotorConfig(**asdict(vsa.MOTOR2))
    c_node_inertia_kg_m2: float = Field(5.0e-5, gt=0.0)  # joined circular splines, S1 cranks
    f2_node_inertia_kg_m2: float = Field(5.0e-5, gt=0.0)  # HD2 dynamic spline, S2 cranks
    link: LinkConfig = LinkConfig()
    output_encoder: OutputEncoderConfig = OutputEncoderConfig()
    torque_sensor: TorqueSensorConfig = TorqueSensorConfig()
    power_on_positions_rad: tuple[float, float] = (0.0, 0.0)
    """Position actual (rad) of the motor1 and motor2 drives at power-up, the actuator
    relaxed: drives that do not power up at zero (absolute encoders, or counts a previous
    session left)."""
    seed: int = Field(0, ge=0)

    @model_validator(mode="after")
    def _preset_feasible(self) -> Self:
        model = self.to_model()
        held = vsa.equilibrium(model, 0.0, model.preset_max_rad).motor_torques_nm[1]
        if abs(float(held)) > model.motor2.max_torque_nm:
            raise ValueError(f"motor 2 cannot hold the rated preset {model.preset_max_rad} rad")
        return self

    def to_model(self) -> vsa.VsaParams:
        """The actuator as the pure model's record (true parameters)."""
        section = self.four_bar if self.spring_kind == "four_bar" else self.sinh
        spring = section.to_spring()
        return vsa.VsaParams(spring1=spring, spring2=spring, motor1=self.motor1.to_model(),
                             motor2=self.motor2.to_model(), harmonic_ratio=self.harmonic_ratio,
                             stage_ratio=self.stage_ratio, preset_max_rad=section.preset_max_rad,
                             link_damping_nm_s_per_rad=self.link_damping_nm_s_per_rad)
