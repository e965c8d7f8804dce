"""Configuration of the simulated elastic mobile cable robot (SI units, validated).

The true robot deliberately differs a little from the paper's nominal values (spring rates
46/55/88 N/m, rest lengths 700/700/690 mm, exact geometry) so that calibration matters.
"""

from __future__ import annotations

from typing import Self

from pydantic import BaseModel, ConfigDict, Field, model_validator

from models.cable_robot import CableRobotParams
from sim.plants.cable.tracker_source import TrackerParams

Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]
Vec6 = tuple[float, float, float, float, float, float]


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class TrueRobotParams(_Frozen):
    """The robot as built: what calibration and the planner's nominal model try to match."""

    side_distance_m: float = Field(0.254, gt=0.0)
    spring_rate_n_per_m: Vec3 = (47.38, 53.90, 91.52)  # nominal +3 %, -2 %, +4 %
    rest_length_m: Vec3 = (0.702, 0.698, 0.688)  # nominal +2, -2, -2 mm
    vertex_offsets_m: tuple[Vec2, Vec2, Vec2] = ((0.0010, -0.0005), (-0.0008, 0.0012),
                                                  (0.0005, 0.0008))
    slider_travel_m: Vec2 = (0.040, 0.320)
    max_spring_extension_m: float = Field(0.100, gt=0.0)

    @model_validator(mode="after")
    def _positive(self) -> Self:
        if min(self.spring_rate_n_per_m) <= 0.0 or min(self.rest_length_m) <= 0.0:
            raise ValueError("spring rates and rest lengths must be positive")
        return self

    def to_model(self) -> CableRobotParams:
        """The same robot as the pure model's parameter record."""
        return CableRobotParams(
            side_distance_m=self.side_distance_m,
            spring_rate_n_per_m=self.spring_rate_n_per_m,
            rest_length_m=self.rest_length_m,
            vertex_offsets_m=self.vertex_offsets_m,
            slider_travel_m=self.slider_travel_m,
            max_spring_extension_m=self.max_spring_extension_m,
        )


class FrictionParams(_Frozen):
    """Stick/slip friction: break-away threshold, sliding (Coulomb) and viscous parts."""

    static_n: float = Field(ge=0.0)
    coulomb_n: float = Field(ge=0.0)
    viscous_n_s_per_m: float = Field(ge=0.0)

    @model_validator(mode="after")
    def _static_above_coulomb(self) -> Self:
        if self.static_n < self.coulomb_n:
            raise ValueError("static friction must be at least the Coulomb friction")
        return self


class SliderParams(_Frozen):
    """One slider axis: motor shaft direct-coupled to a ball screw moving the carriage.

    The motor shaft sees rotor + screw inertia plus the carriage mass reflected through the
    lead: J = rotor_inertia + carriage_mass (lead / 2 pi)^2. Friction of screw, bearings and
    carriage is given as force at the carriage. Hard stops are stiff spring-dampers at the rail
    ends; a contact force above `hard_stop_force_limit_n` is a crash.
    """

    screw_lead_m: float = Field(0.008, gt=0.0)  # carriage travel per motor revolution
    rotor_inertia_kg_m2: float = Field(1.0e-5, gt=0.0)  # rotor, coupling and screw
    carriage_mass_kg: float = Field(0.35, gt=0.0)  # carriage and pulley
    friction: FrictionParams = FrictionParams(static_n=3.5, coulomb_n=3.0,
                                              viscous_n_s_per_m=10.0)
    hard_stops_m: Vec2 = (0.030, 0.330)
    hard_stop_stiffness_n_per_m: float = Field(1.0e6, gt=0.0)
    hard_stop_damping_n_s_per_m: float = Field(2000.0, ge=0.0)
    hard_stop_force_limit_n: float = Field(200.0, gt=0.0)
    shaft_zero_m: Vec6 = (0.0,) * 6  # slider position where each shaft angle reads 0 rad


class EndEffectorParams(_Frozen):
    """Point-mass platform on four casters."""

    mass_kg: float = Field(0.30, gt=0.0)
    friction: FrictionParams = FrictionParams(static_n=0.12, coulomb_n=0.08,
                                              viscous_n_s_per_m=0.8)


class DisturbanceParams(_Frozen):
    """External force on the end-effector: constant plus a seeded Gauss-Markov random part."""

    constant_n: Vec2 = (0.0, 0.0)
    random_std_n: float = Field(0.05, ge=0.0)  # per component, stationary
    correlation_time_s: float = Field(0.3, gt=0.0)


class ForceSensorParams(_Frozen):
    """In-line cable force sensor used for spring calibration."""

    noise_std_n: float = Field(0.005, ge=0.0)


class CablePlantParams(_Frozen):
    """Everything the simulated cable robot needs; `seed` makes every random stream repeatable."""

    robot: TrueRobotParams = TrueRobotParams()
    slider: SliderParams = SliderParams()
    end_effector: EndEffectorParams = EndEffectorParams()
    disturbance: DisturbanceParams = DisturbanceParams()
    force_sensor: ForceSensorParams = ForceSensorParams()
    tracker: TrackerParams = TrackerParams()  # for the runtime's SimulatedTracker on this plant
    # slider positions at power-up, axis order slider11, slider12, ..., slider32: wherever
    # the sliders were left, a few mm off their home switches (so the procedures must home)
    initial_slider_positions_m: Vec6 = (0.216, 0.176, 0.205, 0.185, 0.171, 0.177)
    # where each rail's home switch changes state (m); it is active on the idler side
    home_switches_m: Vec6 = (0.211, 0.180, 0.202, 0.180, 0.175, 0.180)
    # where the end-effector starts at rest; None: its elastic equilibrium
    initial_ee_position_m: Vec2 | None = None
    seed: int = 0

    @model_validator(mode="after")
    def _sliders_between_stops(self) -> Self:
        low, high = self.slider.hard_stops_m
        if not all(low < p < high for p in self.initial_slider_positions_m):
            raise ValueError(f"initial slider positions must lie between the hard stops "
                             f"{low} m and {high} m")
        if not all(low < p < high for p in self.home_switches_m):
            raise ValueError(f"home switches must lie between the hard stops {low} m and "
                             f"{high} m")
        return self
