"""What a mode of operation may use of the drive it runs in: the DriveHost protocol.

Modes (sim.cia402.modes, sim.cia402.homing and vendor modes) reach their drive only through
this protocol, so a drive of another vendor hosts the same modes by implementing it.
Positions are in the drive's frame (rad of the motor shaft, zero where power-on or homing put
it), velocities in rad/s, torques in N m; `units` converts the dictionary's device units.
"""

from __future__ import annotations

from typing import Protocol

from protocols.units import DriveUnits
from sim.canopen.od_store import ObjectStore
from sim.cia402.servo_loops import ServoLoops


class DriveHost(Protocol):
    """The drive side of a mode: dictionary, servo loops, units, actual values and faults."""

    @property
    def store(self) -> ObjectStore:
        """The drive's object dictionary: set-points and parameters the mode reads."""
        ...

    @property
    def loops(self) -> ServoLoops:
        """The servo loops that turn the mode's demand into motor torque."""
        ...

    @property
    def units(self) -> DriveUnits:
        """Device units <-> SI; replaced when the rated torque changes, so read it each time."""
        ...

    def position_rad(self) -> float:
        """Position actual in the drive's frame (rad of the motor shaft)."""
        ...

    def velocity_rad_s(self) -> float:
        """Velocity actual of the motor shaft (rad/s)."""
        ...

    def set_position(self, position_rad: float) -> float:
        """Redefine the current position as `position_rad` (homing); returns the frame shift
        (rad) to subtract from positions held in the old frame."""
        ...

    def accepted_target(self, increments: int) -> int | None:
        """The target position (increments) the drive moves to when told `increments`, under
        its software position limits; None when it refuses the target (it has faulted)."""
        ...

    def raise_fault(self, error_code: int) -> None:
        """A fault condition: EMCY `error_code`, then the FAULT state with the power off."""
        ...

    def home_switch(self) -> bool | None:
        """The state of the home switch wired to the drive (True: active), None without one."""
        ...
