"""EPOS4 device units <-> SI, the one place where they are converted.

Device units: position in encoder increments (quadrature counts) of the motor shaft, velocity
in rpm of the motor shaft (0x606C, 0x60FF, 0x6081, ...), acceleration in rpm/s (0x6083/4/5),
torque in per-mille of the motor rated torque 0x6076, which an EPOS4 holds in micro-N m (not
mN m as CiA 402 says; the reference DCF holds 512871 for a 0.51 N m motor).
SI -> device conversions round to the nearest integer and raise ValueError naming the object
when the result does not fit its data type; device -> SI conversions cannot fail.
"""

import math
from dataclasses import dataclass, field

from protocols.datatypes import (
    INTEGER16,
    INTEGER32,
    UNSIGNED16,
    UNSIGNED32,
    integer_range,
    type_name,
)
from protocols.objects import (
    FOLLOWING_ERROR_WINDOW,
    HOMING_ACCELERATION,
    HOMING_SPEEDS,
    MAX_MOTOR_SPEED,
    MAX_PROFILE_VELOCITY,
    MAX_TORQUE,
    POSITION_ACTUAL_VALUE,
    POSITION_WINDOW,
    PROFILE_ACCELERATION,
    PROFILE_DECELERATION,
    PROFILE_VELOCITY,
    QUICK_STOP_DECELERATION,
    SOFTWARE_POSITION_LIMIT,
    TARGET_POSITION,
    TARGET_TORQUE,
    TARGET_VELOCITY,
    TORQUE_ACTUAL_VALUE,
    TORQUE_OFFSET,
    VELOCITY_ACTUAL_VALUE,
    VELOCITY_OFFSET,
)

_RPM_PER_RAD_S = 60.0 / (2.0 * math.pi)

# Objects each conversion may produce: index -> (name, data type).
_POSITION = {
    POSITION_ACTUAL_VALUE: ("position actual value", INTEGER32),
    TARGET_POSITION: ("target position", INTEGER32),
    SOFTWARE_POSITION_LIMIT: ("software position limit", INTEGER32),
    FOLLOWING_ERROR_WINDOW: ("following error window", UNSIGNED32),
    POSITION_WINDOW: ("position window", UNSIGNED32),
}
_VELOCITY = {
    VELOCITY_ACTUAL_VALUE: ("velocity actual value", INTEGER32),
    TARGET_VELOCITY: ("target velocity", INTEGER32),
    VELOCITY_OFFSET: ("velocity offset", INTEGER32),
    PROFILE_VELOCITY: ("profile velocity", UNSIGNED32),
    MAX_PROFILE_VELOCITY: ("max profile velocity", UNSIGNED32),
    MAX_MOTOR_SPEED: ("max motor speed", UNSIGNED32),
    HOMING_SPEEDS: ("homing speeds", UNSIGNED32),
}
_ACCELERATION = {
    PROFILE_ACCELERATION: ("profile acceleration", UNSIGNED32),
    PROFILE_DECELERATION: ("profile deceleration", UNSIGNED32),
    QUICK_STOP_DECELERATION: ("quick stop deceleration", UNSIGNED32),
    HOMING_ACCELERATION: ("homing acceleration", UNSIGNED32),
}
_TORQUE = {
    TARGET_TORQUE: ("target torque", INTEGER16),
    TORQUE_ACTUAL_VALUE: ("torque actual value", INTEGER16),
    TORQUE_OFFSET: ("torque offset", INTEGER16),
    MAX_TORQUE: ("max torque", UNSIGNED16),
}


def _with_ranges(objects: dict[int, tuple[str, int]]) -> dict[int, tuple[str, int, int, int]]:
    """index -> (name, data type, lowest, highest value), so a conversion looks up once."""
    return {index: (name, data_type, *integer_range(data_type))
            for index, (name, data_type) in objects.items()}


_POSITION_RANGES = _with_ranges(_POSITION)
_VELOCITY_RANGES = _with_ranges(_VELOCITY)
_ACCELERATION_RANGES = _with_ranges(_ACCELERATION)
_TORQUE_RANGES = _with_ranges(_TORQUE)


def _device_integer(value: float, objects: dict[int, tuple[str, int, int, int]], index: int,
                    unit: str) -> int:
    """`value` rounded, checked against the data type of object `index` of `objects`."""
    entry = objects.get(index)
    if entry is None:
        raise ValueError(f"0x{index:04X} takes no value in {unit}")
    name, data_type, low, high = entry
    rounded = round(value) if math.isfinite(value) else None
    if rounded is None or not low <= rounded <= high:
        raise ValueError(f"0x{index:04X} {name}: {value:.6g} {unit} outside "
                         f"{type_name(data_type)} range [{low}, {high}]")
    return rounded


@dataclass(frozen=True)
class DriveUnits:
    """Scale factors of one drive axis.

    increments_per_rev: encoder quadrature counts per motor revolution.
    rated_torque_uNm: motor rated torque 0x6076 in micro-N m.
    gear_ratio: motor revolutions per output (spindle, pulley) revolution; linear axes only.
    mm_per_rev: travel in mm per output revolution of a linear axis, None for rotary axes.
    """

    increments_per_rev: int
    rated_torque_uNm: int  # noqa: N815 (micro-N m, as the interface spec names it)
    gear_ratio: float = 1.0
    mm_per_rev: float | None = None
    _increments_per_rad: float = field(init=False, repr=False, compare=False)
    _permille_per_nm: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.increments_per_rev <= 0 or self.rated_torque_uNm <= 0 or self.gear_ratio <= 0:
            raise ValueError(f"drive units need positive scale factors: {self}")
        if self.mm_per_rev is not None and self.mm_per_rev <= 0:
            raise ValueError(f"mm_per_rev must be positive, got {self.mm_per_rev}")
        object.__setattr__(self, "_increments_per_rad", self.increments_per_rev / (2 * math.pi))
        object.__setattr__(self, "_permille_per_nm", 1e9 / self.rated_torque_uNm)

    @property
    def rated_torque_nm(self) -> float:
        """Motor rated torque in N m."""
        return self.rated_torque_uNm * 1e-6

    @property
    def motor_rad_per_m(self) -> float:
        """Motor-shaft angle (rad) per metre of travel of a linear axis."""
        if self.mm_per_rev is None:
            raise ValueError("a rotary axis (mm_per_rev None) has no linear conversion")
        return 2 * math.pi * self.gear_ratio * 1000.0 / self.mm_per_rev

    def rad_to_increments(self, angle_rad: float, index: int = 0x607A) -> int:
        """Motor-shaft angle -> increments for position object `index`."""
        return _device_integer(angle_rad * self._increments_per_rad, _POSITION_RANGES, index,
                               "increments")

    def increments_to_rad(self, increments: int) -> float:
        """Increments -> motor-shaft angle in rad."""
        return increments / self._increments_per_rad

    def rad_s_to_rpm(self, velocity_rad_s: float, index: int = 0x60FF) -> int:
        """Motor-shaft velocity -> rpm for velocity object `index`."""
        return _device_integer(velocity_rad_s * _RPM_PER_RAD_S, _VELOCITY_RANGES, index, "rpm")

    def rpm_to_rad_s(self, rpm: int) -> float:
        """rpm -> motor-shaft velocity in rad/s."""
        return rpm / _RPM_PER_RAD_S

    def rad_s2_to_rpm_s(self, acceleration_rad_s2: float, index: int = 0x6083) -> int:
        """Motor-shaft acceleration -> rpm/s for acceleration object `index`."""
        return _device_integer(acceleration_rad_s2 * _RPM_PER_RAD_S, _ACCELERATION_RANGES, index,
                               "rpm/s")

    def rpm_s_to_rad_s2(self, rpm_s: int) -> float:
        """rpm/s -> motor-shaft acceleration in rad/s^2."""
        return rpm_s / _RPM_PER_RAD_S

    def nm_to_permille(self, torque_nm: float, index: int = 0x6071) -> int:
        """Motor torque -> per-mille of rated torque for torque object `index`."""
        return _device_integer(torque_nm * self._permille_per_nm, _TORQUE_RANGES, index,
                               "per-mille")

    def permille_to_nm(self, permille: int) -> float:
        """Per-mille of rated torque -> motor torque in N m."""
        return permille / self._permille_per_nm

    def m_to_increments(self, position_m: float, index: int = 0x607A) -> int:
        """Linear-axis position -> increments for position object `index`."""
        return self.rad_to_increments(position_m * self.motor_rad_per_m, index)

    def increments_to_m(self, increments: int) -> float:
        """Increments -> linear-axis position in m."""
        return self.increments_to_rad(increments) / self.motor_rad_per_m
