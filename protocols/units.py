"""CiA 402 drive device units <-> SI, the one place where they are converted.

Device units: position in encoder increments (quadrature counts) of the motor shaft; velocity
and acceleration in the drive's `VelocityUnit` (increments/s and increments/s^2 as CiA 402
has them without a factor group, or rpm and rpm/s of the motor shaft as an EPOS4 has them);
torque in per-mille of the motor rated torque 0x6076, which CiA 402 holds in mN m and an EPOS4
in micro-N m (`RatedTorqueUnit`; the reference DCF holds 512871 for a 0.51 N m motor).
SI -> device conversions round to the nearest integer and raise ValueError naming the object
when the result does not fit its data type; device -> SI conversions cannot fail.
"""

import math
from dataclasses import dataclass, field
from enum import Enum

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
    MOTOR_RATED_TORQUE,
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
_RATED_TORQUE = {MOTOR_RATED_TORQUE: ("motor rated torque", UNSIGNED32)}


def _with_ranges(objects: dict[int, tuple[str, int]]) -> dict[int, tuple[str, int, int, int]]:
    """index -> (name, data type, lowest, highest value), so a conversion looks up once."""
    return {index: (name, data_type, *integer_range(data_type))
            for index, (name, data_type) in objects.items()}


_POSITION_RANGES = _with_ranges(_POSITION)
_VELOCITY_RANGES = _with_ranges(_VELOCITY)
_ACCELERATION_RANGES = _with_ranges(_ACCELERATION)
_TORQUE_RANGES = _with_ranges(_TORQUE)
_RATED_TORQUE_RANGES = _with_ranges(_RATED_TORQUE)


def _device_integer(value: float, objects: dict[int, tuple[str, int, int, int]], index: int,
                    unit: str) -> int:
    """`value` rounded, checked against the data type of object `index` of `objects`."""
    entry = objects.get(index)
    if entry is None:
        raise ValueError(f"0x{index:04X} takes no value in {unit}")
    name, data_type, low, high = entry
    try:
        rounded = round(value)
    except (OverflowError, ValueError):  # infinite, NaN
        rounded = None
    if rounded is None or not low <= rounded <= high:
        raise ValueError(f"0x{index:04X} {name}: {value:.6g} {unit} outside "
                         f"{type_name(data_type)} range [{low}, {high}]")
    return rounded


class RatedTorqueUnit(Enum):
    """Unit of the motor rated torque 0x6076: (N m per unit, name)."""

    MILLI_NM = (1e-3, "mN m")
    """As CiA 402 defines it."""
    MICRO_NM = (1e-6, "micro-N m")
    """As an EPOS4 stores it."""

    @property
    def nm(self) -> float:
        """N m per unit."""
        return float(self.value[0])

    @property
    def label(self) -> str:
        """The unit's name."""
        return str(self.value[1])


class VelocityUnit(Enum):
    """Unit of a drive's velocity objects; its acceleration objects use the same per second."""

    INCREMENTS_PER_S = "increments/s"
    """Position increments per second: CiA 402 without a factor group."""
    RPM = "rpm"
    """Motor-shaft revolutions per minute: the EPOS4."""


@dataclass(frozen=True)
class VelocityScale:
    """Velocities (rad/s) and accelerations (rad/s^2) of the motor shaft <-> a device unit.

    per_rad_s: device units per rad/s (and per rad/s^2); unit: the velocity unit's name.
    """

    per_rad_s: float
    unit: str

    def to_device(self, velocity_rad_s: float, index: int = TARGET_VELOCITY) -> int:
        """Motor-shaft velocity -> device value for velocity object `index`."""
        return _device_integer(velocity_rad_s * self.per_rad_s, _VELOCITY_RANGES, index,
                               self.unit)

    def to_rad_s(self, value: int) -> float:
        """Device velocity -> motor-shaft velocity in rad/s."""
        return value / self.per_rad_s

    def acceleration_to_device(self, acceleration_rad_s2: float,
                               index: int = PROFILE_ACCELERATION) -> int:
        """Motor-shaft acceleration -> device value for acceleration object `index`."""
        return _device_integer(acceleration_rad_s2 * self.per_rad_s, _ACCELERATION_RANGES,
                               index, f"{self.unit}/s")

    def acceleration_to_rad_s2(self, value: int) -> float:
        """Device acceleration -> motor-shaft acceleration in rad/s^2."""
        return value / self.per_rad_s


RPM = VelocityScale(_RPM_PER_RAD_S, VelocityUnit.RPM.value)
"""rpm and rpm/s of the motor shaft."""


@dataclass(frozen=True)
class DriveUnits:
    """Scale factors of one drive axis (motor shaft).

    increments_per_rev: encoder quadrature counts per motor revolution.
    rated_torque_uNm: motor rated torque in micro-N m (the finer of the units a drive may
    hold it in; `rated_torque_value` gives 0x6076 in the drive's own unit).
    """

    increments_per_rev: int
    rated_torque_uNm: int  # noqa: N815 (micro-N m, as the interface spec names it)
    _increments_per_rad: float = field(init=False, repr=False, compare=False)
    _permille_per_nm: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.increments_per_rev <= 0 or self.rated_torque_uNm <= 0:
            raise ValueError(f"drive units need positive scale factors: {self}")
        object.__setattr__(self, "_increments_per_rad", self.increments_per_rev / (2 * math.pi))
        object.__setattr__(self, "_permille_per_nm", 1e9 / self.rated_torque_uNm)

    @property
    def rated_torque_nm(self) -> float:
        """Motor rated torque in N m."""
        return self.rated_torque_uNm * 1e-6

    def rated_torque_value(self, unit: RatedTorqueUnit) -> int:
        """Motor rated torque as 0x6076 holds it in `unit`."""
        return _device_integer(self.rated_torque_nm / unit.nm, _RATED_TORQUE_RANGES,
                               MOTOR_RATED_TORQUE, unit.label)

    def velocity_scale(self, unit: VelocityUnit) -> VelocityScale:
        """The conversions of velocity objects in `unit`."""
        if unit is VelocityUnit.RPM:
            return RPM
        return VelocityScale(self._increments_per_rad, unit.value)

    def rad_to_increments(self, angle_rad: float, index: int = TARGET_POSITION) -> int:
        """Motor-shaft angle -> increments for position object `index`."""
        return _device_integer(angle_rad * self._increments_per_rad, _POSITION_RANGES, index,
                               "increments")

    def increments_to_rad(self, increments: int) -> float:
        """Increments -> motor-shaft angle in rad."""
        return increments / self._increments_per_rad

    def rad_s_to_rpm(self, velocity_rad_s: float, index: int = TARGET_VELOCITY) -> int:
        """Motor-shaft velocity -> rpm for velocity object `index`."""
        return RPM.to_device(velocity_rad_s, index)

    def rpm_to_rad_s(self, rpm: int) -> float:
        """rpm -> motor-shaft velocity in rad/s."""
        return RPM.to_rad_s(rpm)

    def rad_s2_to_rpm_s(self, acceleration_rad_s2: float, index: int = PROFILE_ACCELERATION
                        ) -> int:
        """Motor-shaft acceleration -> rpm/s for acceleration object `index`."""
        return RPM.acceleration_to_device(acceleration_rad_s2, index)

    def rpm_s_to_rad_s2(self, rpm_s: int) -> float:
        """rpm/s -> motor-shaft acceleration in rad/s^2."""
        return RPM.acceleration_to_rad_s2(rpm_s)

    def nm_to_permille(self, torque_nm: float, index: int = TARGET_TORQUE) -> int:
        """Motor torque -> per-mille of rated torque for torque object `index`."""
        return _device_integer(torque_nm * self._permille_per_nm, _TORQUE_RANGES, index,
                               "per-mille")

    def permille_to_nm(self, permille: int) -> float:
        """Per-mille of rated torque -> motor torque in N m."""
        return permille / self._permille_per_nm
