"""Maxon EPOS4 drive on the master side (CiA 402 over CANopen), in SI units of the motor shaft.

`configure()` brings the node up and writes its configuration and PDO mapping in
pre-operational, then starts it. CiA 402 state changes go by SDO (controlword written, then
the statusword read back until the expected state shows). Cyclic set-points (CST, CSP, CSV)
are checked against the safety limits in SI, stored in the RPDO buffer and sent by
`send_rpdos()`; TPDOs arriving after a SYNC are decoded into SI attributes. PPM moves and
homing are started by SDO and waited for on the statusword.

PDO layout (TPDOs synchronous, every SYNC; RPDOs applied at once, type 255):
  TPDO1 statusword, position actual, torque actual   TPDO2 velocity actual
  RPDO1 controlword, target torque, target position  (sent in CST and CSP)
  RPDO2 controlword, target velocity                 (sent in CSV)
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass

from canopen.objectdictionary import ObjectDictionary

from drivers.canopen_node import CanopenNode, NodeConfig
from drivers.errors import BusTimeout, DeviceFaultError, HomingError, SafetyLimitError
from drivers.network import MasterNetwork
from drivers.pdo_config import PdoKind
from protocols.cia402 import (
    Controlword,
    Mode,
    State,
    Statusword,
    controlword_path,
    next_state,
    state_from_statusword,
)
from protocols.emcy import error_name
from protocols.od import find_variable
from protocols.pdo import TRANSMISSION_EVENT_PROFILE
from protocols.units import DriveUnits

log = logging.getLogger(__name__)

ERROR_CODE = 0x603F
CONTROLWORD = 0x6040
STATUSWORD = 0x6041
MODES_OF_OPERATION = 0x6060
MODES_DISPLAY = 0x6061
POSITION_ACTUAL = 0x6064
FOLLOWING_ERROR_WINDOW = 0x6065
VELOCITY_ACTUAL = 0x606C
TARGET_TORQUE = 0x6071
MAX_TORQUE = 0x6072
RATED_TORQUE = 0x6076
TORQUE_ACTUAL = 0x6077
TARGET_POSITION = 0x607A
SOFTWARE_POSITION_LIMIT = 0x607D
MAX_PROFILE_VELOCITY = 0x607F
MAX_MOTOR_SPEED = 0x6080
PROFILE_VELOCITY = 0x6081
PROFILE_ACCELERATION = 0x6083
PROFILE_DECELERATION = 0x6084
QUICK_STOP_DECELERATION = 0x6085
HOMING_METHOD = 0x6098
HOMING_SPEEDS = 0x6099
HOMING_ACCELERATION = 0x609A
TARGET_VELOCITY = 0x60FF

TPDO_OBJECTS = (
    ((STATUSWORD, 0), (POSITION_ACTUAL, 0), (TORQUE_ACTUAL, 0)),
    ((VELOCITY_ACTUAL, 0),),
)
RPDO_OBJECTS = (
    ((CONTROLWORD, 0), (TARGET_TORQUE, 0), (TARGET_POSITION, 0)),
    ((CONTROLWORD, 0), (TARGET_VELOCITY, 0)),
)
TPDO_TRANSMISSION = 1  # every SYNC
RPDO_TRANSMISSION = TRANSMISSION_EVENT_PROFILE  # applied on reception
_MODES = frozenset(Mode)

Step = Callable[[], object]
"""One communication cycle of the caller's clock (SYNC, TPDOs, RPDOs): how waits on motion
let time pass in lock-step."""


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


@dataclass(frozen=True)
class DriveConfig(NodeConfig):
    """Drive settings written at configuration (motor shaft, SI).

    profile_velocity_rad_s: PPM speed (None: the velocity limit); profile acceleration and
    deceleration, quick-stop deceleration in rad/s^2; following_error_window_rad (None: keep
    the device's); device_limit_margin_rad: how far outside the safety range the drive's own
    software limits 0x607D sit; state_timeout_s: longest wait for a CiA 402 state or mode;
    halt_timeout_s: longest wait for a quick stop to come to rest in `safe_stop`.
    """

    profile_velocity_rad_s: float | None = None
    profile_acceleration_rad_s2: float = 1000.0
    profile_deceleration_rad_s2: float = 1000.0
    quick_stop_deceleration_rad_s2: float = 5000.0
    following_error_window_rad: float | None = None
    device_limit_margin_rad: float = 0.1
    state_timeout_s: float = 0.5
    halt_timeout_s: float = 0.5


class EposDrive(CanopenNode):
    """One EPOS4 axis on the master side.

    Fed by the TPDOs of each cycle (SI, motor shaft): statusword, position_rad,
    velocity_rad_s, torque_nm; `fresh` is True once both TPDOs of the current SYNC cycle have
    arrived. Commands raise the pending DeviceFaultError (see CanopenNode) until fault_reset.
    """

    def __init__(self, network: MasterNetwork, node_id: int, od: ObjectDictionary,
                 units: DriveUnits, limits: DriveLimits, config: DriveConfig | None = None) -> None:
        super().__init__(network, node_id, od, config or DriveConfig())
        self.units = units
        self.limits = limits
        self.mode: Mode | None = None
        self.statusword = 0
        self.position_rad = 0.0
        self.velocity_rad_s = 0.0
        self.torque_nm = 0.0
        self.tpdos = tuple(self.pdo_layout(PdoKind.TPDO, n, objects, TPDO_TRANSMISSION)
                           for n, objects in enumerate(TPDO_OBJECTS, start=1))
        self.rpdos = tuple(self.pdo_layout(PdoKind.RPDO, n, objects, RPDO_TRANSMISSION)
                           for n, objects in enumerate(RPDO_OBJECTS, start=1))
        self.expected_tpdo_cob_ids = tuple(layout.can_id for layout in self.tpdos)
        self._controlword = 0
        self._target_torque_permille = 0
        self._target_position_increments = 0
        self._target_position_rad = 0.0
        self._target_velocity_rpm = 0
        self._stamps = [-1, -1]
        self._unpack_tpdo1 = self.tpdos[0].unpack
        self._unpack_tpdo2 = self.tpdos[1].unpack
        network.subscribe(self.expected_tpdo_cob_ids[0], self._on_tpdo1)
        network.subscribe(self.expected_tpdo_cob_ids[1], self._on_tpdo2)

    # --- set-up -----------------------------------------------------------------------------
    def configure(self) -> None:
        """Wait for the node, configure it in pre-operational, map the PDOs, start it."""
        self.wait_ready()
        self.configure_communication()
        self._configure_drive()
        self.map_pdos(PdoKind.TPDO, self.tpdos)
        self.map_pdos(PdoKind.RPDO, self.rpdos)
        self.start()
        self.read_statusword()
        display = int(self.sdo.read(MODES_DISPLAY))
        self.mode = Mode(display) if display in _MODES else None

    def _configure_drive(self) -> None:
        units, limits, config = self.units, self.limits, self.config
        low_rad, high_rad = limits.position_rad
        margin = config.device_limit_margin_rad
        velocity = config.profile_velocity_rad_s or limits.velocity_rad_s
        writes = [
            (RATED_TORQUE, 0, units.rated_torque_uNm),
            (SOFTWARE_POSITION_LIMIT, 1,
             units.rad_to_increments(low_rad - margin, SOFTWARE_POSITION_LIMIT)),
            (SOFTWARE_POSITION_LIMIT, 2,
             units.rad_to_increments(high_rad + margin, SOFTWARE_POSITION_LIMIT)),
            (MAX_PROFILE_VELOCITY, 0, units.rad_s_to_rpm(limits.velocity_rad_s,
                                                         MAX_PROFILE_VELOCITY)),
            (MAX_MOTOR_SPEED, 0, units.rad_s_to_rpm(limits.velocity_rad_s, MAX_MOTOR_SPEED)),
            (PROFILE_VELOCITY, 0, units.rad_s_to_rpm(velocity, PROFILE_VELOCITY)),
            (PROFILE_ACCELERATION, 0, units.rad_s2_to_rpm_s(config.profile_acceleration_rad_s2,
                                                            PROFILE_ACCELERATION)),
            (PROFILE_DECELERATION, 0, units.rad_s2_to_rpm_s(config.profile_deceleration_rad_s2,
                                                            PROFILE_DECELERATION)),
            (QUICK_STOP_DECELERATION, 0, units.rad_s2_to_rpm_s(
                config.quick_stop_deceleration_rad_s2, QUICK_STOP_DECELERATION)),
            (MAX_TORQUE, 0, units.nm_to_permille(limits.torque_nm, MAX_TORQUE)),
        ]
        if config.following_error_window_rad is not None:
            writes.append((FOLLOWING_ERROR_WINDOW, 0, units.rad_to_increments(
                config.following_error_window_rad, FOLLOWING_ERROR_WINDOW)))
        for index, sub, value in writes:
            var = find_variable(self.od, index, sub)
            if var is not None and var.writable:
                self.sdo.write(index, sub, value)

    # --- CiA 402 states ---------------------------------------------------------------------
    @property
    def state(self) -> State:
        """CiA 402 state of the last statusword received (TPDO or SDO)."""
        return state_from_statusword(self.statusword)

    def read_statusword(self) -> int:
        """Read 0x6041 by SDO (also updates `statusword`)."""
        self.statusword = int(self.sdo.read(STATUSWORD))
        return self.statusword

    def check(self) -> None:
        """Raise the pending fault (EMCY, or fault bit of the statusword) or a lost heartbeat."""
        if self.fault is None and self.statusword & Statusword.FAULT:
            self._record_device_fault()
        super().check()

    def _record_device_fault(self) -> None:
        """Fault bit without EMCY: name the fault from 0x603F."""
        code = int(self.sdo.read(ERROR_CODE))
        self.fault = DeviceFaultError(self.node_id, code, error_name(code))
        self.fault_history.append(self.fault)

    def enable(self) -> None:
        """Shutdown, switch on, enable operation, holding the present position."""
        self.read_statusword()
        self.check()
        self._hold_setpoints()
        self._go_to(State.OPERATION_ENABLED)

    def disable(self) -> None:
        """Disable voltage: the drive ends in SWITCH ON DISABLED (no torque)."""
        self.read_statusword()
        self.check()
        self._go_to(State.SWITCH_ON_DISABLED)

    def quick_stop(self) -> None:
        """Quick stop: stop on the quick-stop ramp; from a disabled state, disable voltage."""
        self.check()
        self._write_controlword(Controlword.QUICK_STOP)
        self._wait_state((State.QUICK_STOP_ACTIVE, State.SWITCH_ON_DISABLED))

    def fault_reset(self) -> None:
        """Forget the recorded fault and reset the drive's (0 -> 1 edge of controlword bit 7).

        A fault that persists comes back as a new EMCY or fault bit.
        """
        self.clear_fault()
        self.read_statusword()
        if self.state is State.FAULT:
            self._write_controlword(Controlword.DISABLE_VOLTAGE)
            self._write_controlword(Controlword.FAULT_RESET)
            self._wait_state((State.SWITCH_ON_DISABLED,), fault_is_error=False)

    def safe_stop(self, step: Step | None = None) -> None:
        """Leave the drive disabled whatever happened; logs problems, never raises.

        Zero set-points, quick stop if enabled (waiting up to `halt_timeout_s` for standstill,
        cycling `step` if given), then disable voltage.
        """
        self._target_torque_permille = self._target_velocity_rpm = 0
        try:
            if self.read_statusword() & Statusword.OPERATION_ENABLED:
                self._write_controlword(Controlword.QUICK_STOP)
                self._wait_status(Statusword.TARGET_REACHED, "standstill after quick stop",
                                  self.config.halt_timeout_s, step)
        except Exception as exc:  # a safe stop goes on whatever failed
            log.warning("node %d: safe stop: quick stop failed: %s", self.node_id, exc)
        try:
            self._write_controlword(Controlword.DISABLE_VOLTAGE)
            self._wait_state((State.SWITCH_ON_DISABLED, State.FAULT))
        except Exception as exc:
            log.error("node %d: safe stop: disable voltage failed: %s", self.node_id, exc)

    def _go_to(self, target: State) -> None:
        """Walk the CiA 402 state machine to `target`, one acknowledged controlword at a time."""
        state = self.state
        for controlword in controlword_path(state, target):
            expected = next_state(state, controlword, self._controlword)
            self._write_controlword(controlword)
            state = self._wait_state((expected,))

    def _write_controlword(self, controlword: int) -> None:
        """Write 0x6040 by SDO and keep the RPDO copy in step, so cyclic RPDOs never undo it."""
        self.sdo.write(CONTROLWORD, 0, controlword)
        self._controlword = controlword

    def _wait_state(self, states: tuple[State, ...], fault_is_error: bool = True) -> State:
        """Read the statusword until the drive is in one of `states` (SDO, state_timeout_s);
        a fault on the way raises DeviceFaultError unless `fault_is_error` is False."""
        deadline = time.monotonic() + self.config.state_timeout_s
        while True:
            self.read_statusword()
            state = self.state
            if state in states:
                return state
            if fault_is_error and state in (State.FAULT, State.FAULT_REACTION_ACTIVE):
                self.check()
            if time.monotonic() > deadline:
                raise BusTimeout(f"node {self.node_id} to reach "
                                 f"{' or '.join(s.value for s in states)} (now {state.value})",
                                 self.config.state_timeout_s)

    # --- modes and cyclic set-points ----------------------------------------------------------
    def set_mode(self, mode: Mode) -> None:
        """Switch the mode of operation (0x6060) and wait until 0x6061 shows it.

        Set-points are first set to hold the present position (zero velocity, zero torque).
        """
        self.check()
        self.mode = None
        self._hold_setpoints(Mode(mode))
        self.sdo.write(MODES_OF_OPERATION, 0, int(mode))
        deadline = time.monotonic() + self.config.state_timeout_s
        while int(self.sdo.read(MODES_DISPLAY)) != mode:
            if time.monotonic() > deadline:
                raise BusTimeout(f"node {self.node_id} to show mode {Mode(mode).name}",
                                 self.config.state_timeout_s)
        self.mode = Mode(mode)

    def _hold_setpoints(self, mode: Mode | None = None) -> None:
        """Make every set-point hold the drive where it is, in the buffers and on the device."""
        mode = self.mode if mode is None else mode
        position = int(self.sdo.read(POSITION_ACTUAL))
        self._target_position_increments = position
        self._target_position_rad = self.units.increments_to_rad(position)
        self._target_velocity_rpm = self._target_torque_permille = 0
        if mode is Mode.CSP:
            self.sdo.write(TARGET_POSITION, 0, position)
        elif mode is Mode.CSV:
            self.sdo.write(TARGET_VELOCITY, 0, 0)
        elif mode is Mode.CST:
            self.sdo.write(TARGET_TORQUE, 0, 0)

    def set_target_torque(self, torque_nm: float) -> None:
        """CST set-point (N m), sent by the next `send_rpdos()`."""
        if self.fault is not None:
            raise self.fault
        limit = self.limits.torque_nm
        if not -limit <= torque_nm <= limit:
            raise SafetyLimitError("target torque", torque_nm, limit, "N m")
        self._target_torque_permille = self.units.nm_to_permille(torque_nm)

    def set_target_position(self, position_rad: float) -> None:
        """CSP set-point (rad), sent by the next `send_rpdos()`.

        Besides the position range, the step from the previous set-point may not imply a
        speed above the velocity limit.
        """
        if self.fault is not None:
            raise self.fault
        self._check_position(position_rad)
        speed = abs(position_rad - self._target_position_rad) / self.config.cycle_period_s
        if speed > self.limits.velocity_rad_s:
            raise SafetyLimitError("CSP set-point step speed", speed, self.limits.velocity_rad_s,
                                   "rad/s")
        self._target_position_increments = self.units.rad_to_increments(position_rad)
        self._target_position_rad = position_rad

    def set_target_velocity(self, velocity_rad_s: float) -> None:
        """CSV set-point (rad/s), sent by the next `send_rpdos()`."""
        if self.fault is not None:
            raise self.fault
        self._check_velocity("target velocity", velocity_rad_s)
        self._target_velocity_rpm = self.units.rad_s_to_rpm(velocity_rad_s)

    def _check_position(self, position_rad: float) -> None:
        low, high = self.limits.position_rad
        if not low <= position_rad <= high:
            raise SafetyLimitError("target position", position_rad, (low, high), "rad")

    def _check_velocity(self, quantity: str, velocity_rad_s: float) -> None:
        limit = self.limits.velocity_rad_s
        if not -limit <= velocity_rad_s <= limit:
            raise SafetyLimitError(quantity, velocity_rad_s, limit, "rad/s")

    def send_rpdos(self) -> None:
        """Send this cycle's set-points: RPDO1 in CST/CSP, RPDO2 in CSV, nothing otherwise."""
        mode = self.mode
        if mode is Mode.CST or mode is Mode.CSP:
            rpdo = self.rpdos[0]
            self.network.send(rpdo.can_id, rpdo.pack((self._controlword,
                                                      self._target_torque_permille,
                                                      self._target_position_increments)))
        elif mode is Mode.CSV:
            rpdo = self.rpdos[1]
            self.network.send(rpdo.can_id, rpdo.pack((self._controlword,
                                                      self._target_velocity_rpm)))

    @property
    def fresh(self) -> bool:
        """True when both TPDOs have arrived since the last SYNC."""
        sync_count = self.network.sync_count
        return self._stamps[0] == sync_count and self._stamps[1] == sync_count

    def _on_tpdo1(self, data: bytes | bytearray, _timestamp_s: float) -> None:
        self.statusword, position, torque = self._unpack_tpdo1(data)
        self.position_rad = self.units.increments_to_rad(position)
        self.torque_nm = self.units.permille_to_nm(torque)
        self._stamps[0] = self.network.mark_fresh(self._stamps[0])

    def _on_tpdo2(self, data: bytes | bytearray, _timestamp_s: float) -> None:
        (velocity,) = self._unpack_tpdo2(data)
        self.velocity_rad_s = self.units.rpm_to_rad_s(velocity)
        self._stamps[1] = self.network.mark_fresh(self._stamps[1])

    # --- profile position and homing --------------------------------------------------------
    def start_move(self, position_rad: float, velocity_rad_s: float | None = None,
                   step: Step | None = None) -> None:
        """Start a PPM move to `position_rad` (rad), at `velocity_rad_s` if given (rad/s).

        Switches to PPM and enables the drive if needed; returns once the drive acknowledged
        the new set-point (statusword bit 12), waiting with `step` if given.
        """
        self.check()
        self._check_position(position_rad)
        if velocity_rad_s is not None:
            self._check_velocity("profile velocity", velocity_rad_s)
        self._ensure_enabled(Mode.PPM)
        if velocity_rad_s is not None:
            self.sdo.write(PROFILE_VELOCITY, 0,
                           self.units.rad_s_to_rpm(abs(velocity_rad_s), PROFILE_VELOCITY))
        self.sdo.write(TARGET_POSITION, 0, self.units.rad_to_increments(position_rad))
        self._raise_bit4(Controlword.NEW_SETPOINT | Controlword.CHANGE_SET_IMMEDIATELY)
        self._wait_status(Statusword.SETPOINT_ACKNOWLEDGE, "set-point acknowledge",
                          self.config.state_timeout_s, step)
        self._write_controlword(Controlword.ENABLE_OPERATION)

    def move_to(self, position_rad: float, velocity_rad_s: float | None = None, *,
                timeout_s: float = 10.0, step: Step | None = None) -> None:
        """PPM move to `position_rad` (rad) and wait until target reached (timeout in s)."""
        self.start_move(position_rad, velocity_rad_s, step)
        self._wait_status(Statusword.TARGET_REACHED, "target reached", timeout_s, step)

    def start_homing(self, method: int, switch_speed_rad_s: float, zero_speed_rad_s: float,
                     acceleration_rad_s2: float) -> None:
        """Start homing with CiA 402 `method` (0x6098), speeds in rad/s, acceleration rad/s^2."""
        self.check()
        self._check_velocity("homing switch search speed", switch_speed_rad_s)
        self._check_velocity("homing zero search speed", zero_speed_rad_s)
        units, sdo = self.units, self.sdo
        self._ensure_enabled(Mode.HMM)
        sdo.write(HOMING_METHOD, 0, method)
        sdo.write(HOMING_SPEEDS, 1, units.rad_s_to_rpm(abs(switch_speed_rad_s), HOMING_SPEEDS))
        sdo.write(HOMING_SPEEDS, 2, units.rad_s_to_rpm(abs(zero_speed_rad_s), HOMING_SPEEDS))
        sdo.write(HOMING_ACCELERATION, 0,
                  units.rad_s2_to_rpm_s(acceleration_rad_s2, HOMING_ACCELERATION))
        self._raise_bit4(Controlword.HOMING_START)

    def home(self, method: int, switch_speed_rad_s: float, zero_speed_rad_s: float,
             acceleration_rad_s2: float, *, timeout_s: float = 30.0,
             step: Step | None = None) -> None:
        """Home and wait for homing attained (timeout in s); HomingError on homing error."""
        self.start_homing(method, switch_speed_rad_s, zero_speed_rad_s, acceleration_rad_s2)
        self._wait_status(Statusword.HOMING_ATTAINED | Statusword.TARGET_REACHED,
                          "homing attained", timeout_s, step, Statusword.HOMING_ERROR)
        self._write_controlword(Controlword.ENABLE_OPERATION)

    def _ensure_enabled(self, mode: Mode) -> None:
        if self.mode is not mode:
            self.set_mode(mode)
        self.read_statusword()
        if self.state is not State.OPERATION_ENABLED:
            self.enable()

    def _raise_bit4(self, bits: int) -> None:
        """Controlword bit 4 (new set-point, homing start) acts on its 0 -> 1 edge."""
        if self._controlword & Controlword.NEW_SETPOINT:
            self._write_controlword(Controlword.ENABLE_OPERATION)
        self._write_controlword(Controlword.ENABLE_OPERATION | bits)

    def _wait_status(self, bits: int, what: str, timeout_s: float, step: Step | None,
                     error_bits: int = 0) -> None:
        """Wait until all `bits` of the statusword are set (see `_status_updates`)."""
        for _ in self._status_updates(timeout_s, step):
            self.check()
            if self.statusword & error_bits:
                raise HomingError(self.node_id, self.statusword)
            if self.statusword & bits == bits:
                return
        raise BusTimeout(f"node {self.node_id}: {what} (statusword 0x{self.statusword:04X})",
                         timeout_s)

    def _status_updates(self, timeout_s: float, step: Step | None) -> Iterator[None]:
        """Yield after each statusword update for `timeout_s` (s): with `step`, one per cycle
        from the TPDO (timeout counted in cycle periods, so lock-step time passes); without,
        reading it by SDO (wall clock)."""
        if step is None:
            deadline = time.monotonic() + timeout_s
            while True:
                self.read_statusword()
                yield
                if time.monotonic() > deadline:
                    return
        for _ in range(math.ceil(timeout_s / self.config.cycle_period_s)):
            step()
            yield
