"""[dut] of the cable-robot bench: the elastic mobile cable robot as its description gives it.

The nominal robot of the paper (frame, springs, rest lengths, slider travel, the springs'
extension limit) with the tolerances of that description: how far a rest length may be from its
nominal value before calibration, and how far a frame vertex may sit from its drawn position.
The robot keys are [plant.robot] keys too and default the simulated robot; the shipped
[plant.robot] gives the robot as built (other springs, rest lengths, vertex offsets), so that
calibration matters.
"""

from __future__ import annotations

from typing import Any, Self

from pydantic import BaseModel, ConfigDict, Field, model_validator

from models.cable_robot import CableRobotParams
from protocols.errors import BadInputError

_NOMINAL = CableRobotParams()
ROBOT_KEYS = ("side_distance_m", "spring_rate_n_per_m", "rest_length_m", "slider_travel_m",
              "max_spring_extension_m")
"""The description's keys that are [plant.robot] keys (same name, same unit)."""

Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]


class CableRobotDutDescription(BaseModel):
    """The cable robot under test as described (SI), with the description's tolerances."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    side_distance_m: float = Field(_NOMINAL.side_distance_m, gt=0.0)
    """Centre of the frame to each side."""
    spring_rate_n_per_m: Vec3 = _NOMINAL.spring_rate_n_per_m
    rest_length_m: Vec3 = _NOMINAL.rest_length_m
    slider_travel_m: Vec2 = _NOMINAL.slider_travel_m
    max_spring_extension_m: float = Field(_NOMINAL.max_spring_extension_m, gt=0.0)
    rest_length_tolerance_m: float = Field(0.005, ge=0.0, le=0.05)
    """How far an uncalibrated rest length may be from its nominal value: the margin the
    monitors keep from slack and from the maximum extension on the nominal model."""
    vertex_tolerance_m: float = Field(0.0015, ge=0.0, le=0.05)
    """How far a frame vertex may sit from its drawn position (any direction): the geometric
    uncertainty of a cable length computed in the nominal geometry (95 %)."""

    @model_validator(mode="after")
    def _positive(self) -> Self:
        if min(self.spring_rate_n_per_m) <= 0.0 or min(self.rest_length_m) <= 0.0:
            raise ValueError("spring rates and rest lengths must be positive")
        if not 0.0 <= self.slider_travel_m[0] < self.slider_travel_m[1]:
            raise ValueError("slider travel must be (min, max) with 0 <= min < max")
        return self

    def to_model(self) -> CableRobotParams:
        """The described robot as the pure model's record (the drawn frame: no offsets)."""
        return CableRobotParams(side_distance_m=self.side_distance_m,
                                spring_rate_n_per_m=self.spring_rate_n_per_m,
                                rest_length_m=self.rest_length_m,
                                slider_travel_m=self.slider_travel_m,
                                max_spring_extension_m=self.max_spring_extension_m)


def plant_defaults(dut: CableRobotDutDescription) -> dict[str, Any]:
    """The [plant] keys that follow [dut]: the robot's geometry, springs and limits."""
    described = dut.model_dump(mode="json")
    return {"robot": {key: described[key] for key in ROBOT_KEYS}}


def described_robot(dut: object) -> CableRobotDutDescription:
    """`dut` as the cable robot's description; BadInputError for another bench's."""
    if not isinstance(dut, CableRobotDutDescription):
        raise BadInputError(f"this procedure needs the cable-robot bench's [dut] description, "
                            f"not {type(dut).__name__}")
    return dut
