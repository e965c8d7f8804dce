"""A linear slider axis moved by a CiA 402 drive, in metres: travel and speed checked first.

Slider positions are in m along the rail; the drive sees its motor shaft in rad through the
slider's geometry (drivers.slider_limits; `zero_m` is where the drive reads 0 increments).
An incremental encoder reads 0 wherever the slider powered up: homing on the rail's home
switch (`home_switch_m`, active on the idler side of it: CiA 402 method 21) makes the drive
read the switch's position there, so positions mean the rail's. The slider's safety limits
are checked in m and m/s before a command reaches the drive, whose own limits (rad) are
derived from them. The drive's API stays available on the axis (delegated, in rad), so a
slider axis is a `Drive` too.
"""

from __future__ import annotations

from drivers.drive_limits import DriveLimits
from drivers.drive_waits import Step
from drivers.interfaces import Drive
from drivers.slider_limits import SliderGeometry, SliderLimits
from protocols.cia402 import Mode, State
from protocols.pdo import PdoLayout

HOME_SWITCH_METHOD = 21
"""CiA 402 homing on a negative home switch (active below its edge), ending moving positive."""


class SliderAxis:
    """A drive moving a slider: the slider API in m, and the drive's API (rad) delegated.

    Build the drive with `limits.drive_limits(geometry)` (ValueError if its limits are wider);
    commands through the slider API are checked against the slider limits first, then by
    the drive.
    """

    def __init__(self, drive: Drive, geometry: SliderGeometry, limits: SliderLimits,
                 home_switch_m: float | None = None) -> None:
        allowed, given = limits.drive_limits(geometry), drive.limits
        if (given.position_rad[0] < allowed.position_rad[0]
                or given.position_rad[1] > allowed.position_rad[1]
                or given.velocity_rad_s > allowed.velocity_rad_s
                or given.torque_nm > allowed.torque_nm):
            raise ValueError(f"node {drive.node_id}: drive limits {given} are wider than the "
                             f"slider's {allowed}")
        self.drive = drive
        self.geometry = geometry
        self.slider_limits = limits
        self.home_switch_m = home_switch_m
        """Where the rail's home switch changes state (m); None: the rail has none."""
        self.node_id = drive.node_id
        self.expected_tpdo_cob_ids = drive.expected_tpdo_cob_ids

    # --- the slider in metres -----------------------------------------------------------
    @property
    def position_m(self) -> float:
        """Slider position from the last TPDO (m)."""
        return self.geometry.position_m(self.drive.position_rad)

    @property
    def velocity_m_s(self) -> float:
        """Slider speed from the last TPDO (m/s)."""
        return self.drive.velocity_rad_s / self.geometry.rad_per_m

    def set_target_m(self, position_m: float) -> None:
        """CSP set-point (m), sent by the next `send_rpdos()`."""
        self.slider_limits.check_travel(position_m)
        self.drive.set_target_position(self.geometry.motor_rad(position_m))

    def move_to_m(self, position_m: float, speed_m_s: float | None = None, *,
                  timeout_s: float = 10.0, step: Step | None = None) -> None:
        """PPM move to `position_m` (m) at `speed_m_s` (m/s) if given, waiting for target
        reached (timeout in s)."""
        self.slider_limits.check_travel(position_m)
        velocity_rad_s = None
        if speed_m_s is not None:
            self.slider_limits.check_speed(speed_m_s)
            velocity_rad_s = speed_m_s * self.geometry.rad_per_m
        self.drive.move_to(self.geometry.motor_rad(position_m), velocity_rad_s,
                           timeout_s=timeout_s, step=step)

    def home_m(self, method: int, switch_speed_m_s: float, zero_speed_m_s: float,
               acceleration_m_s2: float, *, timeout_s: float = 30.0,
               step: Step | None = None) -> None:
        """Home with homing `method`, speeds in m/s, acceleration in m/s^2 (timeout in s)."""
        self.slider_limits.check_speed(switch_speed_m_s)
        self.slider_limits.check_speed(zero_speed_m_s)
        k = self.geometry.rad_per_m
        self.drive.home(method, switch_speed_m_s * k, zero_speed_m_s * k, acceleration_m_s2 * k,
                        timeout_s=timeout_s, step=step)

    def start_homing_on_switch(self, search_speed_m_s: float, approach_speed_m_s: float,
                               acceleration_m_s2: float) -> None:
        """Start homing on the rail's home switch (method 21; speeds m/s, m/s^2): the drive
        will read `home_switch_m` there. Wait for it with `homing_attained` (every cycle)."""
        if self.home_switch_m is None:
            raise ValueError(f"node {self.node_id}: the slider's rail has no home switch "
                             "(home_switch_m)")
        self.slider_limits.check_speed(search_speed_m_s)
        self.slider_limits.check_speed(approach_speed_m_s)
        k = self.geometry.rad_per_m
        self.drive.set_home_position(self.geometry.motor_rad(self.home_switch_m))
        self.drive.start_homing(HOME_SWITCH_METHOD, search_speed_m_s * k, approach_speed_m_s * k,
                                acceleration_m_s2 * k)

    # --- the drive, delegated (SliderAxis is a Drive in rad of the motor shaft too) ------
    @property
    def fresh(self) -> bool:
        """True when the drive's TPDOs of the current SYNC cycle have arrived."""
        return self.drive.fresh

    @property
    def state(self) -> State:
        """The drive's CiA 402 state."""
        return self.drive.state

    @property
    def mode(self) -> Mode | None:
        """The drive's mode of operation."""
        return self.drive.mode

    @property
    def position_rad(self) -> float:
        """The motor shaft's position (rad)."""
        return self.drive.position_rad

    @property
    def velocity_rad_s(self) -> float:
        """The motor shaft's velocity (rad/s)."""
        return self.drive.velocity_rad_s

    @property
    def torque_nm(self) -> float:
        """The motor's torque (N m)."""
        return self.drive.torque_nm

    @property
    def limits(self) -> DriveLimits:
        """The drive's limits (motor shaft)."""
        return self.drive.limits

    @property
    def tpdos(self) -> tuple[PdoLayout, ...]:
        """The drive's TPDO layouts."""
        return self.drive.tpdos

    @property
    def rpdos(self) -> tuple[PdoLayout, ...]:
        """The drive's RPDO layouts."""
        return self.drive.rpdos

    def configure(self) -> None:
        """Configure and start the drive."""
        self.drive.configure()

    def check(self) -> None:
        """Raise the drive's pending fault or a lost heartbeat."""
        self.drive.check()

    def set_mode(self, mode: Mode) -> None:
        """Switch the drive's mode of operation."""
        self.drive.set_mode(mode)

    def enable(self) -> None:
        """Enable the drive, holding where it is."""
        self.drive.enable()

    def disable(self) -> None:
        """Disable the drive's voltage."""
        self.drive.disable()

    def quick_stop(self) -> None:
        """Quick-stop the drive."""
        self.drive.quick_stop()

    def fault_reset(self) -> None:
        """Reset the drive's fault."""
        self.drive.fault_reset()

    def safe_stop(self, step: Step | None = None) -> None:
        """Leave the drive disabled whatever happened (never raises)."""
        self.drive.safe_stop(step)

    @property
    def halt_timeout_s(self) -> float:
        """The drive's longest wait to come to rest on its quick-stop ramp (s)."""
        return self.drive.halt_timeout_s

    @property
    def cycle_period_s(self) -> float:
        """The drive's communication cycle period (s)."""
        return self.drive.cycle_period_s

    @property
    def silent(self) -> bool:
        """The drive's TPDOs stopped coming."""
        return self.drive.silent

    @property
    def at_rest(self) -> bool:
        """The drive at rest after its quick stop."""
        return self.drive.at_rest

    def read_statusword(self) -> int:
        """Read the drive's statusword by SDO."""
        return self.drive.read_statusword()

    def begin_safe_stop(self) -> bool:
        """Quick-stop the drive; True while it ramps down (never raises)."""
        return self.drive.begin_safe_stop()

    def finish_safe_stop(self) -> None:
        """Disable the drive (never raises)."""
        self.drive.finish_safe_stop()

    def set_target_torque(self, torque_nm: float) -> None:
        """CST set-point of the motor (N m)."""
        self.drive.set_target_torque(torque_nm)

    def set_target_position(self, position_rad: float) -> None:
        """CSP set-point of the motor shaft (rad)."""
        self.drive.set_target_position(position_rad)

    def set_target_velocity(self, velocity_rad_s: float) -> None:
        """CSV set-point of the motor shaft (rad/s)."""
        self.drive.set_target_velocity(velocity_rad_s)

    def send_rpdos(self) -> None:
        """Send the drive's set-points of this cycle."""
        self.drive.send_rpdos()

    def start_move(self, position_rad: float, velocity_rad_s: float | None = None,
                   step: Step | None = None) -> None:
        """Start a PPM move of the motor shaft (rad, rad/s)."""
        self.drive.start_move(position_rad, velocity_rad_s, step)

    def move_to(self, position_rad: float, velocity_rad_s: float | None = None, *,
                timeout_s: float = 10.0, step: Step | None = None) -> None:
        """PPM move of the motor shaft (rad, rad/s), waiting for target reached (s)."""
        self.drive.move_to(position_rad, velocity_rad_s, timeout_s=timeout_s, step=step)

    def start_homing(self, method: int, switch_speed_rad_s: float, zero_speed_rad_s: float,
                     acceleration_rad_s2: float) -> None:
        """Start homing the motor shaft (rad/s, rad/s^2)."""
        self.drive.start_homing(method, switch_speed_rad_s, zero_speed_rad_s,
                                acceleration_rad_s2)

    def home(self, method: int, switch_speed_rad_s: float, zero_speed_rad_s: float,
             acceleration_rad_s2: float, *, timeout_s: float = 30.0,
             step: Step | None = None) -> None:
        """Home the motor shaft (rad/s, rad/s^2), waiting for homing attained (s)."""
        self.drive.home(method, switch_speed_rad_s, zero_speed_rad_s, acceleration_rad_s2,
                        timeout_s=timeout_s, step=step)

    def set_home_position(self, position_rad: float) -> None:
        """The motor shaft's position (rad) at home, for the next homing."""
        self.drive.set_home_position(position_rad)

    def homing_attained(self) -> bool:
        """The drive's homing attained (HomingError on a homing error)."""
        return self.drive.homing_attained()

    def finish_homing(self) -> None:
        """Drop the drive's homing start bit."""
        self.drive.finish_homing()
