"""What the runtime and the procedures need of the drivers, as typed protocols.

`Driver` is every node driver the runtime configures and clocks; `Drive` a CiA 402 motion drive
(SI of its motor shaft) with cyclic set-points, PPM moves and homing; `Sensor` a node whose
TPDO carries one process value per SYNC. Drivers satisfy them structurally.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from drivers.drive_limits import DriveLimits
from drivers.drive_waits import Step
from drivers.safe_stop import Stoppable
from protocols.cia402 import Mode, State
from protocols.pdo import PdoLayout


@runtime_checkable
class Driver(Protocol):
    """A node's driver as the runtime sees it: configured once, then checked every cycle."""

    @property
    def node_id(self) -> int:
        """CANopen node-ID."""
        ...

    @property
    def expected_tpdo_cob_ids(self) -> tuple[int, ...]:
        """COB-IDs of the TPDOs the node sends after every SYNC."""
        ...

    @property
    def fresh(self) -> bool:
        """True when every expected TPDO of the current SYNC cycle has arrived."""
        ...

    def configure(self) -> None:
        """Bring the node up: configuration and PDO mapping in pre-operational, NMT start."""
        ...

    def check(self) -> None:
        """Raise the node's pending fault, or HeartbeatLostError if it fell silent."""
        ...


@runtime_checkable
class Drive(Driver, Stoppable, Protocol):
    """A CiA 402 drive in SI of its motor shaft (rad, rad/s, N m, s); a teardown stops
    several together (drivers.safe_stop.stop_drives)."""

    @property
    def state(self) -> State:
        """CiA 402 state of the last statusword received."""
        ...

    @property
    def mode(self) -> Mode | None:
        """Mode of operation the drive shows (None before configuration or while switching)."""
        ...

    @property
    def position_rad(self) -> float:
        """Position from the last TPDO (rad)."""
        ...

    @property
    def velocity_rad_s(self) -> float:
        """Velocity from the last TPDO (rad/s)."""
        ...

    @property
    def torque_nm(self) -> float:
        """Torque from the last TPDO (N m)."""
        ...

    @property
    def limits(self) -> DriveLimits:
        """Safety limits every command is checked against before the bus."""
        ...

    @property
    def tpdos(self) -> tuple[PdoLayout, ...]:
        """Layouts of the TPDOs the drive sends every SYNC."""
        ...

    @property
    def rpdos(self) -> tuple[PdoLayout, ...]:
        """Layouts of the RPDOs, one of which `send_rpdos` sends per cycle by mode."""
        ...

    def set_mode(self, mode: Mode) -> None:
        """Switch the mode of operation, holding the present position."""
        ...

    def enable(self) -> None:
        """To OPERATION ENABLED, holding the present position."""
        ...

    def disable(self) -> None:
        """To SWITCH ON DISABLED (no torque)."""
        ...

    def quick_stop(self) -> None:
        """Stop on the quick-stop ramp."""
        ...

    def fault_reset(self) -> None:
        """Forget the recorded fault and reset the drive's."""
        ...

    def safe_stop(self, step: Step | None = None) -> None:
        """Leave the drive disabled whatever happened; never raises."""
        ...

    def set_target_torque(self, torque_nm: float) -> None:
        """CST set-point (N m) for the next `send_rpdos`."""
        ...

    def set_target_position(self, position_rad: float) -> None:
        """CSP set-point (rad) for the next `send_rpdos`."""
        ...

    def set_target_velocity(self, velocity_rad_s: float) -> None:
        """CSV set-point (rad/s) for the next `send_rpdos`."""
        ...

    def send_rpdos(self) -> None:
        """Send this cycle's set-points."""
        ...

    def start_move(self, position_rad: float, velocity_rad_s: float | None = None,
                   step: Step | None = None) -> None:
        """Start a PPM move (rad, rad/s)."""
        ...

    def move_to(self, position_rad: float, velocity_rad_s: float | None = None, *,
                timeout_s: float = 10.0, step: Step | None = None) -> None:
        """PPM move (rad, rad/s), waiting for target reached (s)."""
        ...

    def start_homing(self, method: int, switch_speed_rad_s: float, zero_speed_rad_s: float,
                     acceleration_rad_s2: float) -> None:
        """Start homing (rad/s, rad/s^2)."""
        ...

    def home(self, method: int, switch_speed_rad_s: float, zero_speed_rad_s: float,
             acceleration_rad_s2: float, *, timeout_s: float = 30.0,
             step: Step | None = None) -> None:
        """Home, waiting for homing attained (s)."""
        ...

    def set_home_position(self, position_rad: float) -> None:
        """The position (rad) the drive takes at home, for the next homing."""
        ...

    def homing_attained(self) -> bool:
        """Homing attained, from the last statusword (HomingError on a homing error)."""
        ...

    def finish_homing(self) -> None:
        """Drop the homing start bit after homing."""
        ...


@runtime_checkable
class Sensor(Driver, Protocol):
    """A measuring node: one process value in its TPDO on every SYNC (device units)."""

    @property
    def raw_value(self) -> int | float:
        """The last process value received (device units)."""
        ...

    def read_raw(self) -> int | float:
        """Read the process value by SDO (device units)."""
        ...
