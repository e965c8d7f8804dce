"""A slider's mechanics and safety limits: metres along the rail <-> the motor shaft's rad.

`SliderGeometry` converts (lead of the screw or pulley per output revolution, gear ratio,
`zero_m` where the drive reads 0 increments); `SliderLimits` checks travel and speed in m and
m/s and gives the drive's own limits (rad) that follow from them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from drivers.drive_limits import DriveLimits
from drivers.errors import SafetyLimitError


@dataclass(frozen=True)
class SliderGeometry:
    """lead_m_per_rev: slider travel per output revolution (m); gear_ratio: motor revolutions
    per output revolution; zero_m: slider position at drive position 0 (m)."""

    lead_m_per_rev: float
    gear_ratio: float = 1.0
    zero_m: float = 0.0

    def __post_init__(self) -> None:
        if not (self.lead_m_per_rev > 0 and self.gear_ratio > 0):
            raise ValueError(f"slider geometry needs a positive lead and gear ratio: {self}")

    @property
    def rad_per_m(self) -> float:
        """Motor-shaft angle (rad) per metre of slider travel."""
        return 2 * math.pi * self.gear_ratio / self.lead_m_per_rev

    def motor_rad(self, position_m: float) -> float:
        """Motor-shaft angle (rad) at slider position `position_m` (m)."""
        return (position_m - self.zero_m) * self.rad_per_m

    def position_m(self, motor_rad: float) -> float:
        """Slider position (m) at motor-shaft angle `motor_rad` (rad)."""
        return self.zero_m + motor_rad / self.rad_per_m


@dataclass(frozen=True)
class SliderLimits:
    """travel_m: allowed (min, max) slider position (m); max_speed_m_s: bound on |speed|
    (m/s); torque_nm: bound on |motor torque| (N m)."""

    travel_m: tuple[float, float]
    max_speed_m_s: float
    torque_nm: float

    def __post_init__(self) -> None:
        low, high = self.travel_m
        if not (low < high and self.max_speed_m_s > 0 and self.torque_nm > 0):
            raise ValueError(f"slider limits need min < max and positive bounds: {self}")

    def check_travel(self, position_m: float) -> None:
        """`position_m` (m) inside the travel."""
        low, high = self.travel_m
        if not low <= position_m <= high:
            raise SafetyLimitError("slider position", position_m, (low, high), "m")

    def check_speed(self, speed_m_s: float) -> None:
        """|`speed_m_s`| (m/s) within the speed bound."""
        limit = self.max_speed_m_s
        if not -limit <= speed_m_s <= limit:
            raise SafetyLimitError("slider speed", speed_m_s, limit, "m/s")

    def drive_limits(self, geometry: SliderGeometry) -> DriveLimits:
        """The limits of the motor shaft that moves the slider through `geometry`."""
        low, high = self.travel_m
        return DriveLimits(position_rad=(geometry.motor_rad(low), geometry.motor_rad(high)),
                           velocity_rad_s=self.max_speed_m_s * geometry.rad_per_m,
                           torque_nm=self.torque_nm)
