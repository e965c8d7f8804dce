"""A maxon EPOS4 on the master side: the CiA 402 drive with the EPOS4's own units and objects.

Where an EPOS4 differs from CiA 402 (drivers.cia402):
- 0x6076 motor rated torque is held in micro-N m, not mN m (the reference DCF holds 512871 for
  a 0.51 N m motor);
- velocities are rpm and accelerations rpm/s of the motor shaft, not increments/s;
- 0x6080 max motor speed is set to the velocity limit as well as 0x607F max profile velocity;
- homing offers the current-threshold methods -1..-4 (against a hard stop, the threshold in
  0x30B2 in mA) besides the CiA 402 methods, and takes the position at home from the home
  position 0x30B0, not the home offset 0x607C.
"""

from __future__ import annotations

from typing import ClassVar

from drivers.cia402 import CIA402_HOMING_METHODS, Cia402Drive
from drivers.drive_config import SdoWrite
from protocols.objects import EPOS4_CURRENT_THRESHOLD_HOMING, EPOS4_HOME_POSITION, MAX_MOTOR_SPEED
from protocols.units import RatedTorqueUnit

CURRENT_THRESHOLD_HOMING_METHODS = frozenset((-1, -2, -3, -4))
"""EPOS4 homing on a hard stop: the motor current reaching 0x30B2 marks the stop."""


class Epos4Drive(Cia402Drive):
    """One EPOS4 axis on the master side (see Cia402Drive for the API, SI of the motor shaft)."""

    rated_torque_unit: ClassVar[RatedTorqueUnit] = RatedTorqueUnit.MICRO_NM
    homing_methods: ClassVar[frozenset[int]] = (CIA402_HOMING_METHODS
                                                | CURRENT_THRESHOLD_HOMING_METHODS)
    home_position_object: ClassVar[int] = EPOS4_HOME_POSITION

    def configuration_writes(self) -> list[SdoWrite]:
        """The CiA 402 writes and 0x6080 max motor speed at the velocity limit."""
        return [*super().configuration_writes(),
                (MAX_MOTOR_SPEED, 0, self.velocity.to_device(self.limits.velocity_rad_s,
                                                             MAX_MOTOR_SPEED))]

    def set_homing_current_threshold(self, current_a: float) -> None:
        """The motor current (A) at which homing methods -1..-4 take the hard stop as found
        (0x30B2, mA)."""
        self.check()
        if not current_a > 0:
            raise ValueError(f"node {self.node_id}: homing current threshold must be positive, "
                             f"got {current_a} A")
        self.sdo.write(EPOS4_CURRENT_THRESHOLD_HOMING, 0, round(current_a * 1e3))
