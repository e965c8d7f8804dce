"""Safety limits of a drive's motor shaft (SI) and the checks every command passes first.

A command that fails a check raises SafetyLimitError naming the quantity, before anything is
written to the bus. NaN fails every check.
"""

from __future__ import annotations

from dataclasses import dataclass

from drivers.errors import SafetyLimitError


@dataclass(frozen=True)
class DriveLimits:
    """Safety limits of the motor shaft, checked before any command reaches the bus.

    position_rad: allowed (min, max) angle; velocity_rad_s, torque_nm: bounds on magnitude.
    """

    position_rad: tuple[float, float]
    velocity_rad_s: float
    torque_nm: float

    def __post_init__(self) -> None:
        low, high = self.position_rad
        if not (low < high and self.velocity_rad_s > 0 and self.torque_nm > 0):
            raise ValueError(f"drive limits need min < max and positive bounds: {self}")

    def check_position(self, quantity: str, position_rad: float) -> None:
        """`position_rad` (rad) inside the position range."""
        low, high = self.position_rad
        if not low <= position_rad <= high:
            raise SafetyLimitError(quantity, position_rad, (low, high), "rad")

    def check_velocity(self, quantity: str, velocity_rad_s: float) -> None:
        """|`velocity_rad_s`| (rad/s) within the velocity bound."""
        limit = self.velocity_rad_s
        if not -limit <= velocity_rad_s <= limit:
            raise SafetyLimitError(quantity, velocity_rad_s, limit, "rad/s")

    def check_torque(self, quantity: str, torque_nm: float) -> None:
        """|`torque_nm`| (N m) within the torque bound."""
        limit = self.torque_nm
        if not -limit <= torque_nm <= limit:
            raise SafetyLimitError(quantity, torque_nm, limit, "N m")

    def check_step(self, from_rad: float, to_rad: float, period_s: float) -> None:
        """A position set-point step from `from_rad` to `to_rad` (rad) in one cycle of
        `period_s` (s) implies no speed above the velocity bound."""
        speed = abs(to_rad - from_rad) / period_s
        if speed > self.velocity_rad_s:
            raise SafetyLimitError("CSP set-point step speed", speed, self.velocity_rad_s,
                                   "rad/s")
