"""Linear slider axis on an EPOS drive, in mm: travel and speed limits checked before the bus.

Slider positions are in mm along the rail; the drive sees the motor shaft in rad through
`DriveUnits.motor_rad_per_m` (gear ratio and mm per output revolution). `zero_mm` is the slider
position at which the drive reads 0 increments (where homing sets it).
"""

from __future__ import annotations

from dataclasses import dataclass

from canopen.objectdictionary import ObjectDictionary

from drivers.epos import DriveConfig, DriveLimits, EposDrive, Step
from drivers.errors import SafetyLimitError
from drivers.network import MasterNetwork
from protocols.units import DriveUnits


@dataclass(frozen=True)
class SliderLimits:
    """travel_mm: allowed (min, max) slider position; speed_mm_s: bound on |speed|;
    torque_nm: bound on |motor torque|; zero_mm: slider position at drive position 0."""

    travel_mm: tuple[float, float]
    speed_mm_s: float
    torque_nm: float
    zero_mm: float = 0.0


class SliderAxis(EposDrive):
    """An EPOS drive moving a slider: the drive API in rad plus an mm API on top."""

    def __init__(self, network: MasterNetwork, node_id: int, od: ObjectDictionary,
                 units: DriveUnits, limits: SliderLimits, config: DriveConfig | None = None
                 ) -> None:
        self.rad_per_mm = units.motor_rad_per_m * 1e-3
        self.slider_limits = limits
        low_mm, high_mm = limits.travel_mm
        drive_limits = DriveLimits(position_rad=(self._to_rad(low_mm), self._to_rad(high_mm)),
                                   velocity_rad_s=limits.speed_mm_s * self.rad_per_mm,
                                   torque_nm=limits.torque_nm)
        super().__init__(network, node_id, od, units, drive_limits, config)

    def _to_rad(self, position_mm: float) -> float:
        return (position_mm - self.slider_limits.zero_mm) * self.rad_per_mm

    @property
    def position_mm(self) -> float:
        """Slider position from the last TPDO (mm)."""
        return self.slider_limits.zero_mm + self.position_rad / self.rad_per_mm

    @property
    def velocity_mm_s(self) -> float:
        """Slider speed from the last TPDO (mm/s)."""
        return self.velocity_rad_s / self.rad_per_mm

    def _check_travel(self, position_mm: float) -> None:
        low, high = self.slider_limits.travel_mm
        if not low <= position_mm <= high:
            raise SafetyLimitError("slider position", position_mm, (low, high), "mm")

    def _check_speed(self, speed_mm_s: float) -> None:
        limit = self.slider_limits.speed_mm_s
        if not -limit <= speed_mm_s <= limit:
            raise SafetyLimitError("slider speed", speed_mm_s, limit, "mm/s")

    def set_target_mm(self, position_mm: float) -> None:
        """CSP set-point (mm), sent by the next `send_rpdos()`."""
        self._check_travel(position_mm)
        self.set_target_position(self._to_rad(position_mm))

    def move_to_mm(self, position_mm: float, speed_mm_s: float | None = None, *,
                   timeout_s: float = 10.0, step: Step | None = None) -> None:
        """PPM move to `position_mm` (mm) at `speed_mm_s` if given, waiting for target reached."""
        self._check_travel(position_mm)
        velocity_rad_s = None
        if speed_mm_s is not None:
            self._check_speed(speed_mm_s)
            velocity_rad_s = speed_mm_s * self.rad_per_mm
        self.move_to(self._to_rad(position_mm), velocity_rad_s, timeout_s=timeout_s, step=step)

    def home_mm(self, method: int, switch_speed_mm_s: float, zero_speed_mm_s: float,
                acceleration_mm_s2: float, *, timeout_s: float = 30.0,
                step: Step | None = None) -> None:
        """Home with CiA 402 `method`, speeds in mm/s, acceleration in mm/s^2."""
        self._check_speed(switch_speed_mm_s)
        self._check_speed(zero_speed_mm_s)
        k = self.rad_per_mm
        self.home(method, switch_speed_mm_s * k, zero_speed_mm_s * k, acceleration_mm_s2 * k,
                  timeout_s=timeout_s, step=step)
