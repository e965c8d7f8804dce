"""The cyclic set-points of a CiA 402 drive (CST, CSP, CSV), checked in SI, kept in device units.

Each set-point is checked against the drive's safety limits before it is converted and stored;
the drive packs the stored value of its mode into that mode's RPDO at the next `send_rpdos`.
"""

from __future__ import annotations

from drivers.drive_limits import DriveLimits
from protocols.units import DriveUnits, VelocityScale


class CyclicSetpoints:
    """Target torque (per-mille), target position (increments, and rad for the step check)
    and target velocity (device unit) of one drive."""

    def __init__(self, units: DriveUnits, velocity: VelocityScale, limits: DriveLimits,
                 cycle_period_s: float) -> None:
        self.units = units
        self.velocity = velocity
        self.limits = limits
        self.cycle_period_s = cycle_period_s
        self.torque_permille = 0
        self.position_increments = 0
        self.position_rad = 0.0
        self.velocity_value = 0

    def hold(self, position_increments: int) -> None:
        """Hold `position_increments` (the drive's present position): zero velocity, torque."""
        self.position_increments = position_increments
        self.position_rad = self.units.increments_to_rad(position_increments)
        self.stop()

    def stop(self) -> None:
        """Zero velocity and torque set-points."""
        self.velocity_value = self.torque_permille = 0

    def set_torque(self, torque_nm: float) -> None:
        """CST set-point (N m)."""
        self.limits.check_torque("target torque", torque_nm)
        self.torque_permille = self.units.nm_to_permille(torque_nm)

    def set_position(self, position_rad: float) -> None:
        """CSP set-point (rad): inside the position range, and the step from the previous
        set-point may not imply a speed above the velocity limit."""
        self.limits.check_position("target position", position_rad)
        self.limits.check_step(self.position_rad, position_rad, self.cycle_period_s)
        self.position_increments = self.units.rad_to_increments(position_rad)
        self.position_rad = position_rad

    def set_velocity(self, velocity_rad_s: float) -> None:
        """CSV set-point (rad/s)."""
        self.limits.check_velocity("target velocity", velocity_rad_s)
        self.velocity_value = self.velocity.to_device(velocity_rad_s)
