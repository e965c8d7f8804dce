"""A vendor-neutral CiA 402 drive on the master side (over CANopen), in SI of the motor shaft.

`configure()` brings the node up and writes its configuration and PDO mapping in
pre-operational, then starts it. CiA 402 state changes go by SDO (controlword written, then
the statusword read back until the expected state shows). Cyclic set-points (CST, CSP, CSV)
are checked against the safety limits in SI (drivers.cyclic_setpoints), stored in the RPDO
buffer and sent by `send_rpdos()`; TPDOs arriving after a SYNC are decoded into SI
attributes. PPM moves and homing are started by SDO and waited for on the statusword
(drivers.drive_waits).

Device units are those of CiA 402: velocities in increments/s, motor rated torque 0x6076 in
mN m. A drive that differs says so in a subclass (drivers.epos).

PDO layout (TPDOs synchronous, every SYNC; RPDOs applied at once, type 255), each carrying
only what its mode or the run needs, so a 1 kHz cycle leaves the bus its headroom:
  TPDO1 statusword, position actual
  TPDO2 velocity actual, torque actual  (those of `DriveConfig.feedback`; none: not mapped)
  RPDO1 target torque (sent in CST)   RPDO2 target position (CSP)   RPDO3 target velocity (CSV)
The controlword goes by SDO only, so no cyclic frame can repeat an old one.
"""

from __future__ import annotations

import logging
import time
from typing import ClassVar

from canopen.objectdictionary import ObjectDictionary

from drivers.canopen_node import CanopenNode
from drivers.cyclic_setpoints import CyclicSetpoints
from drivers.drive_config import DriveConfig, Feedback, SdoWrite, configuration_writes
from drivers.drive_limits import DriveLimits
from drivers.drive_waits import Step, all_bits, wait_state, wait_status
from drivers.errors import BusTimeout, DeviceFaultError, HomingError, NotReceivedError
from drivers.network import MasterNetwork
from drivers.pdo_config import PdoKind
from drivers.safe_stop import stop_drives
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
from protocols.nmt import NmtCommand
from protocols.objects import (
    CONTROLWORD,
    ERROR_CODE,
    HOME_OFFSET,
    HOMING_ACCELERATION,
    HOMING_METHOD,
    HOMING_SPEEDS,
    MODES_OF_OPERATION,
    MODES_OF_OPERATION_DISPLAY,
    POSITION_ACTUAL_VALUE,
    PROFILE_VELOCITY,
    STATUSWORD,
    TARGET_POSITION,
    TARGET_TORQUE,
    TARGET_VELOCITY,
    TORQUE_ACTUAL_VALUE,
    VELOCITY_ACTUAL_VALUE,
)
from protocols.od import find_variable
from protocols.pdo import TRANSMISSION_EVENT_PROFILE
from protocols.units import DriveUnits, RatedTorqueUnit, VelocityUnit

log = logging.getLogger(__name__)

TPDO1_OBJECTS = ((STATUSWORD, 0), (POSITION_ACTUAL_VALUE, 0))
FEEDBACK_OBJECTS = {Feedback.VELOCITY: (VELOCITY_ACTUAL_VALUE, 0),
                    Feedback.TORQUE: (TORQUE_ACTUAL_VALUE, 0)}
"""What TPDO2 maps for each actual value a run asks for, in this order."""
RPDO_OBJECTS = {Mode.CST: (TARGET_TORQUE, 0), Mode.CSP: (TARGET_POSITION, 0),
                Mode.CSV: (TARGET_VELOCITY, 0)}
"""The one object the RPDO of each cyclic mode carries: RPDO1, RPDO2, RPDO3 in this order."""
TPDO_TRANSMISSION = 1  # every SYNC
RPDO_TRANSMISSION = TRANSMISSION_EVENT_PROFILE  # applied on reception
CIA402_HOMING_METHODS = frozenset((*range(1, 15), *range(17, 31), 33, 34, 35, 37))
"""Homing methods 0x6098 that CiA 402 defines (the others are reserved or vendor-specific)."""
_MODES = frozenset(Mode)


def quick_stop_done(statusword: int) -> bool:
    """After a quick stop: target reached (standstill in QUICK STOP ACTIVE), or the drive
    left operation by itself (quick stop option codes that end in SWITCH ON DISABLED)."""
    return bool(statusword & Statusword.TARGET_REACHED
                or not statusword & Statusword.OPERATION_ENABLED)


class Cia402Drive(CanopenNode):
    """One CiA 402 axis on the master side.

    Fed by the TPDOs of each cycle (SI, motor shaft): statusword, position_rad,
    velocity_rad_s, torque_nm, each raising NotReceivedError until the node has sent it (an
    SDO read of the statusword or of the position counts); `fresh` is True once both TPDOs of
    the current SYNC cycle have arrived. Commands raise the pending DeviceFaultError (see
    CanopenNode) until fault_reset.
    """

    rated_torque_unit: ClassVar[RatedTorqueUnit] = RatedTorqueUnit.MILLI_NM
    """Unit of 0x6076 motor rated torque on this kind of drive."""
    velocity_unit: ClassVar[VelocityUnit] = VelocityUnit.RPM
    """Unit of the velocity objects (accelerations: the same per second): rpm of the motor
    shaft, the CiA 402 default of 0x60A9 SI unit velocity; a drive whose factor group says
    otherwise is a subclass that sets it."""
    homing_methods: ClassVar[frozenset[int]] = CIA402_HOMING_METHODS
    """Homing methods 0x6098 this kind of drive accepts."""
    home_position_object: ClassVar[int] = HOME_OFFSET
    """The object homing takes the position at home from (CiA 402: the home offset)."""
    config: DriveConfig

    def __init__(self, network: MasterNetwork, node_id: int, od: ObjectDictionary,
                 units: DriveUnits, limits: DriveLimits, config: DriveConfig | None = None) -> None:
        super().__init__(network, node_id, od, config or DriveConfig())
        self.units = units
        self.velocity = units.velocity_scale(self.velocity_unit)
        self.limits = limits
        self.setpoints = CyclicSetpoints(units, self.velocity, limits, self.config.cycle_period_s)
        self.mode: Mode | None = None
        self._statusword: int | None = None
        self._position_rad: float | None = None
        self._velocity_rad_s: float | None = None
        self._torque_nm: float | None = None
        self.feedback = self.config.feedback
        feedback = [FEEDBACK_OBJECTS[f] for f in Feedback if f in self.feedback]
        self.tpdos = tuple(self.pdo_layout(PdoKind.TPDO, n, objects, TPDO_TRANSMISSION)
                           for n, objects in enumerate((TPDO1_OBJECTS, feedback), start=1)
                           if objects)
        self.rpdos = tuple(self.pdo_layout(PdoKind.RPDO, n, (target,), RPDO_TRANSMISSION)
                           for n, target in enumerate(RPDO_OBJECTS.values(), start=1))
        self._rpdo_by_mode = dict(zip(RPDO_OBJECTS, self.rpdos, strict=True))
        self.expected_tpdo_cob_ids = tuple(layout.can_id for layout in self.tpdos)
        self._tpdo_names = tuple(f"TPDO{k + 1}" for k in range(len(self.tpdos)))
        self.controlword = 0
        """The controlword last written (by SDO)."""
        self._stopped_by_nmt = False
        self._stamps = [-1] * len(self.tpdos)
        self._unpack_tpdo1 = self.tpdos[0].unpack_integers
        network.subscribe(self.expected_tpdo_cob_ids[0], self._on_tpdo1)
        if len(self.tpdos) > 1:
            self._unpack_tpdo2 = self.tpdos[1].unpack_integers
            self._velocity_in_tpdo2 = Feedback.VELOCITY in self.feedback
            network.subscribe(self.expected_tpdo_cob_ids[1], self._on_tpdo2)

    # --- set-up -----------------------------------------------------------------------------
    def configure(self) -> None:
        """Wait for the node, configure it in pre-operational, map the PDOs, start it."""
        self.wait_ready()
        self.configure_communication()
        for index, sub, value in self.configuration_writes():
            var = find_variable(self.od, index, sub)
            if var is not None and var.writable:
                self.sdo.write(index, sub, value)
        self.map_pdos(PdoKind.TPDO, self.tpdos)
        self.map_pdos(PdoKind.RPDO, self.rpdos)
        self.start()
        self.read_statusword()
        display = int(self.sdo.read(MODES_OF_OPERATION_DISPLAY))
        self.mode = Mode(display) if display in _MODES else None

    def configuration_writes(self) -> list[SdoWrite]:
        """Rated torque, device limits and profile of the drive, in its device units."""
        return configuration_writes(self.config, self.limits, self.units, self.velocity,
                                    self.rated_torque_unit)

    # --- what the node sent -----------------------------------------------------------------
    @property
    def statusword(self) -> int:
        """The last statusword received (TPDO or SDO); NotReceivedError before the first."""
        word = self._statusword
        if word is None:
            raise NotReceivedError(self.node_id, "statusword")
        return word

    @property
    def position_rad(self) -> float:
        """Position actual of the last TPDO, or of the SDO read that holds it (rad)."""
        value = self._position_rad
        if value is None:
            raise NotReceivedError(self.node_id, "position actual")
        return value

    @property
    def velocity_rad_s(self) -> float:
        """Velocity actual of the last TPDO (rad/s)."""
        value = self._velocity_rad_s
        if value is None:
            raise self._not_received(Feedback.VELOCITY)
        return value

    @property
    def torque_nm(self) -> float:
        """Torque actual of the last TPDO (N m)."""
        value = self._torque_nm
        if value is None:
            raise self._not_received(Feedback.TORQUE)
        return value

    def _not_received(self, feedback: Feedback) -> NotReceivedError:
        mapped = "" if feedback in self.feedback else " (not mapped: the run does not read it)"
        return NotReceivedError(self.node_id, feedback.value + mapped)

    # --- CiA 402 states ---------------------------------------------------------------------
    @property
    def state(self) -> State:
        """CiA 402 state of the last statusword received (TPDO or SDO)."""
        return state_from_statusword(self.statusword)

    def read_statusword(self) -> int:
        """Read 0x6041 by SDO (also updates `statusword`)."""
        word = self._statusword = int(self.sdo.read(STATUSWORD))
        return word

    def check(self) -> None:
        """Raise the pending fault (EMCY, or fault bit of the statusword) or a lost heartbeat."""
        if self.fault is None and (self._statusword or 0) & Statusword.FAULT:
            self._record_device_fault()
        super().check()

    def _record_device_fault(self) -> None:
        """Fault bit without EMCY: name the fault from 0x603F."""
        code = int(self.sdo.read(ERROR_CODE))
        name = error_name(code) if code else "statusword fault bit, no error code in 0x603F"
        self.record_fault(DeviceFaultError(self.node_id, code, name))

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
        cycling `step` if given), then disable voltage (drivers.safe_stop.stop_drives, which
        stops several drives together).
        """
        stop_drives((self,), step)

    @property
    def halt_timeout_s(self) -> float:
        """Longest wait for the drive to come to rest on its quick-stop ramp (s)."""
        return self.config.halt_timeout_s

    @property
    def cycle_period_s(self) -> float:
        """The communication cycle period the drive runs on (s)."""
        return self.config.cycle_period_s

    @property
    def at_rest(self) -> bool:
        """The last statusword shows the quick stop done (standstill, or the drive left
        operation by itself)."""
        return self._statusword is not None and quick_stop_done(self._statusword)

    @property
    def silent(self) -> bool:
        """The node's TPDOs stopped coming: nothing sent to it would be answered."""
        return self.node_id in self.network.silent_nodes

    def begin_safe_stop(self) -> bool:
        """Zero set-points and quick stop if enabled; True while the drive ramps down. Never
        raises: a silent node stops by its own heartbeat consumer, one that does not take
        the quick stop by SDO is stopped by NMT (its abort-connection reaction 0x6007)."""
        self.setpoints.stop()
        self._stopped_by_nmt = False
        if self.silent:
            log.warning("node %d: silent; it stops by its own heartbeat consumer", self.node_id)
            self._stop_by_nmt()
            return False
        try:
            if self.read_statusword() & Statusword.OPERATION_ENABLED:
                self._write_controlword(Controlword.QUICK_STOP)
                return True
        except Exception as exc:  # a safe stop goes on whatever failed
            log.warning("node %d: safe stop: quick stop failed: %s", self.node_id, exc)
            self._stop_by_nmt()
        return False

    def finish_safe_stop(self) -> None:
        """Disable voltage, unless the node is silent or was stopped by NMT; never raises."""
        if self.silent or self._stopped_by_nmt:
            return
        try:
            self._write_controlword(Controlword.DISABLE_VOLTAGE)
            self._wait_state((State.SWITCH_ON_DISABLED, State.FAULT))
        except Exception as exc:  # a safe stop goes on whatever failed
            log.error("node %d: safe stop: disable voltage failed: %s", self.node_id, exc)
            self._stop_by_nmt()

    def _stop_by_nmt(self) -> None:
        """NMT stop: a drive that SDO cannot reach performs its abort-connection reaction."""
        self._stopped_by_nmt = True
        log.warning("node %d: NMT stop (the drive's abort-connection reaction)", self.node_id)
        try:
            self.network.nmt(NmtCommand.STOP, self.node_id)
        except Exception as exc:  # the bus itself is gone: nothing more to send
            log.error("node %d: NMT stop failed: %s", self.node_id, exc)

    def _go_to(self, target: State) -> None:
        """Walk the CiA 402 state machine to `target`, one acknowledged controlword at a time."""
        state = self.state
        for controlword in controlword_path(state, target):
            expected = next_state(state, controlword, self.controlword)
            self._write_controlword(controlword)
            state = self._wait_state((expected,))

    def _write_controlword(self, controlword: int) -> None:
        """Write 0x6040 by SDO (the only way it reaches the drive)."""
        self.sdo.write(CONTROLWORD, 0, controlword)
        self.controlword = controlword

    def _wait_state(self, states: tuple[State, ...], fault_is_error: bool = True) -> State:
        return wait_state(self, states, self.config.state_timeout_s, fault_is_error)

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
        while int(self.sdo.read(MODES_OF_OPERATION_DISPLAY)) != mode:
            if time.monotonic() > deadline:
                raise BusTimeout(f"node {self.node_id} to show mode {Mode(mode).name}",
                                 self.config.state_timeout_s)
        self.mode = Mode(mode)

    def _hold_setpoints(self, mode: Mode | None = None) -> None:
        """Make every set-point hold the drive where it is, in the buffers and on the device."""
        mode = self.mode if mode is None else mode
        position = int(self.sdo.read(POSITION_ACTUAL_VALUE))
        self._position_rad = self.units.increments_to_rad(position)
        self.setpoints.hold(position)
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
        self.setpoints.set_torque(torque_nm)

    def set_target_position(self, position_rad: float) -> None:
        """CSP set-point (rad), sent by the next `send_rpdos()`.

        Besides the position range, the step from the previous set-point may not imply a
        speed above the velocity limit.
        """
        if self.fault is not None:
            raise self.fault
        self.setpoints.set_position(position_rad)

    def set_target_velocity(self, velocity_rad_s: float) -> None:
        """CSV set-point (rad/s), sent by the next `send_rpdos()`."""
        if self.fault is not None:
            raise self.fault
        self.setpoints.set_velocity(velocity_rad_s)

    def send_rpdos(self) -> None:
        """Send this cycle's set-point in the RPDO of the mode (CST, CSP, CSV); nothing in
        the other modes."""
        mode, setpoints = self.mode, self.setpoints
        if mode is Mode.CST:
            value = setpoints.torque_permille
        elif mode is Mode.CSP:
            value = setpoints.position_increments
        elif mode is Mode.CSV:
            value = setpoints.velocity_value
        else:
            return
        rpdo = self._rpdo_by_mode[mode]
        self.network.send(rpdo.can_id, rpdo.pack((value,)))

    # --- TPDOs ------------------------------------------------------------------------------
    @property
    def fresh(self) -> bool:
        """True when every TPDO has arrived since the last SYNC."""
        sync_count = self.network.sync_count
        return all(stamp == sync_count for stamp in self._stamps)

    def _on_tpdo1(self, data: bytes | bytearray, _timestamp_s: float) -> None:
        if not self.accept_tpdo(0, data):
            return
        self._statusword, position = self._unpack_tpdo1(data)
        self._position_rad = self.units.increments_to_rad(position)
        self._stamps[0] = self.network.mark_fresh(self._stamps[0])

    def _on_tpdo2(self, data: bytes | bytearray, _timestamp_s: float) -> None:
        if not self.accept_tpdo(1, data):
            return
        values = self._unpack_tpdo2(data)
        if self._velocity_in_tpdo2:
            self._velocity_rad_s = self.velocity.to_rad_s(values[0])
        if len(values) > self._velocity_in_tpdo2:
            self._torque_nm = self.units.permille_to_nm(values[-1])
        self._stamps[1] = self.network.mark_fresh(self._stamps[1])

    def accept_tpdo(self, k: int, data: bytes | bytearray) -> bool:
        """True for a frame TPDO k+1 may carry; a short one, or in lock-step a second one in
        the SYNC cycle, is recorded as the node's fault (FrameError) and dropped."""
        return self.frame_fits(self.tpdos[k], self._tpdo_names[k], data, self._stamps[k])

    # --- profile position and homing --------------------------------------------------------
    def start_move(self, position_rad: float, velocity_rad_s: float | None = None,
                   step: Step | None = None) -> None:
        """Start a PPM move to `position_rad` (rad), at `velocity_rad_s` if given (rad/s).

        Switches to PPM and enables the drive if needed; returns once the drive acknowledged
        the new set-point (statusword bit 12), waiting with `step` if given.
        """
        self.check()
        self.limits.check_position("target position", position_rad)
        if velocity_rad_s is not None:
            self.limits.check_velocity("profile velocity", velocity_rad_s)
        self._ensure_enabled(Mode.PPM)
        if velocity_rad_s is not None:
            self.sdo.write(PROFILE_VELOCITY, 0,
                           self.velocity.to_device(abs(velocity_rad_s), PROFILE_VELOCITY))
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
        """Start homing with `method` (0x6098, one of `homing_methods`), speeds in rad/s,
        acceleration in rad/s^2."""
        self.check()
        if method not in self.homing_methods:
            raise ValueError(f"node {self.node_id}: homing method {method} is not one this "
                             f"drive knows ({', '.join(map(str, sorted(self.homing_methods)))})")
        self.limits.check_velocity("homing switch search speed", switch_speed_rad_s)
        self.limits.check_velocity("homing zero search speed", zero_speed_rad_s)
        velocity, sdo = self.velocity, self.sdo
        self._ensure_enabled(Mode.HMM)
        sdo.write(HOMING_METHOD, 0, method)
        sdo.write(HOMING_SPEEDS, 1, velocity.to_device(abs(switch_speed_rad_s), HOMING_SPEEDS))
        sdo.write(HOMING_SPEEDS, 2, velocity.to_device(abs(zero_speed_rad_s), HOMING_SPEEDS))
        sdo.write(HOMING_ACCELERATION, 0,
                  velocity.acceleration_to_device(acceleration_rad_s2, HOMING_ACCELERATION))
        self._raise_bit4(Controlword.HOMING_START)

    def home(self, method: int, switch_speed_rad_s: float, zero_speed_rad_s: float,
             acceleration_rad_s2: float, *, timeout_s: float = 30.0,
             step: Step | None = None) -> None:
        """Home and wait for homing attained (timeout in s); HomingError on homing error."""
        self.start_homing(method, switch_speed_rad_s, zero_speed_rad_s, acceleration_rad_s2)
        self._wait_status(Statusword.HOMING_ATTAINED | Statusword.TARGET_REACHED,
                          "homing attained", timeout_s, step, Statusword.HOMING_ERROR)
        self.finish_homing()

    def set_home_position(self, position_rad: float) -> None:
        """The position (rad) the drive takes at home, for the next homing."""
        self.check()
        self.sdo.write(self.home_position_object, 0, self.units.rad_to_increments(position_rad))

    def homing_attained(self) -> bool:
        """From the last statusword: True once homing is attained (HomingError on a homing
        error), so several drives can home at once on one clock."""
        self.check()
        statusword = self.statusword
        if statusword & Statusword.HOMING_ERROR:
            raise HomingError(self.node_id, statusword)
        done = Statusword.HOMING_ATTAINED | Statusword.TARGET_REACHED
        return statusword & done == done

    def finish_homing(self) -> None:
        """Drop the homing start bit: the drive holds where homing left it."""
        self._write_controlword(Controlword.ENABLE_OPERATION)

    def _ensure_enabled(self, mode: Mode) -> None:
        if self.mode is not mode:
            self.set_mode(mode)
        self.read_statusword()
        if self.state is not State.OPERATION_ENABLED:
            self.enable()

    def _raise_bit4(self, bits: int) -> None:
        """Controlword bit 4 (new set-point, homing start) acts on its 0 -> 1 edge."""
        if self.controlword & Controlword.NEW_SETPOINT:
            self._write_controlword(Controlword.ENABLE_OPERATION)
        self._write_controlword(Controlword.ENABLE_OPERATION | bits)

    def _wait_status(self, bits: int, what: str, timeout_s: float, step: Step | None,
                     error_bits: int = 0) -> None:
        wait_status(self, all_bits(bits), what, timeout_s, step, self.config.cycle_period_s,
                    error_bits)
