"""A vendor-neutral simulated CiA 402 servo drive: power state machine and modes on the slave
engine.

The controlword acts the moment it is written (SDO, or an RPDO when it is applied); the
statusword follows at once. Every substep the active mode's torque law runs the servo
loops against the plant axis; a drive that is not enabled applies zero torque. Actual values
(0x6064 increments, 0x606C rpm, 0x6077 per-mille of 0x6076) are refreshed once per cycle
through protocols.units. The drive is the DriveHost of its modes.

What a vendor changes sits in the class attributes and methods marked "vendor" below: the
unit of the rated torque, the torque limit without 0x6072, what a target beyond the software
limits does, the homing methods and the modes themselves (sim.epos.drive is one vendor).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from functools import partial
from pathlib import Path
from typing import ClassVar

from protocols.cia402 import (
    Controlword,
    Mode,
    State,
    Statusword,
    modes_from_bits,
    next_state,
    statusword_for,
)
from protocols.objects import (
    ABORT_CONNECTION_OPTION_CODE,
    CONTROLWORD,
    ERROR_CODE,
    HOMING_METHOD,
    MAX_TORQUE,
    MODES_OF_OPERATION,
    MODES_OF_OPERATION_DISPLAY,
    MOTOR_RATED_TORQUE,
    POSITION_ACTUAL_VALUE,
    PROFILE_DECELERATION,
    QUICK_STOP_DECELERATION,
    QUICK_STOP_OPTION_CODE,
    SOFTWARE_POSITION_LIMIT,
    STATUSWORD,
    SUPPORTED_DRIVE_MODES,
    TORQUE_ACTUAL_VALUE,
    VELOCITY_ACTUAL_VALUE,
)
from protocols.od import CIA402_EDS_PATH, load_od
from protocols.sdo import SdoAbortCode
from protocols.units import DriveUnits
from sim.canopen.od_store import ObjectAccessError, ObjectStore, Value, integer
from sim.canopen.slave import SlaveNode
from sim.cia402.drive_host import DriveHost
from sim.cia402.homing import Homing
from sim.cia402.modes import (
    CyclicPosition,
    CyclicTorque,
    CyclicVelocity,
    NoMode,
    OperatingMode,
    ProfilePosition,
    ProfileVelocity,
)
from sim.cia402.profiles import VelocityRamp
from sim.cia402.servo_loops import LoopGains, ServoLoops
from sim.plant import Plant
from sim.virtual_device import VirtualDrive

MODE_CLASSES: Mapping[Mode, Callable[[DriveHost], OperatingMode]] = {
    Mode.PPM: ProfilePosition, Mode.PVM: ProfileVelocity, Mode.HMM: Homing,
    Mode.CSP: CyclicPosition, Mode.CSV: CyclicVelocity, Mode.CST: CyclicTorque,
}
"""The modes a CiA 402 drive can run, by 0x6060 value."""
_POWERED = frozenset({State.OPERATION_ENABLED, State.QUICK_STOP_ACTIVE,
                      State.FAULT_REACTION_ACTIVE})
_QUICK_STOP_TO_DISABLED = frozenset({0, 1, 2, 3, 4})  # 0x605A: others stay in QUICK STOP
_QUICK_STOP_PROFILE_DECEL = frozenset({1, 5})  # 0x605A: brake with 0x6084 instead of 0x6085
_QUICK_STOP_OPTION_DEFAULT = 2  # without 0x605A: brake with 0x6085, then SWITCH ON DISABLED
_ABORT_CONNECTION_DEFAULT = 1  # without 0x6007: a lost master is a fault (CiA 402's default)
_ABORT_COMMANDS = {2: Controlword.DISABLE_VOLTAGE, 3: Controlword.QUICK_STOP}
"""0x6007 option -> the command the drive gives itself when its master is lost."""
COMMUNICATION_ERROR = 0x8100
"""EMCY / 0x603F code of a lost connection that no heartbeat timeout named (NMT stop)."""
STANDSTILL_RAD_S = 1.0
"""Below this shaft speed (rad/s, under 10 rpm) a drive at the end of its quick-stop ramp
counts as halted: target reached, or on to SWITCH ON DISABLED."""
_LIMIT_MIN = (SOFTWARE_POSITION_LIMIT, 1)
_LIMIT_MAX = (SOFTWARE_POSITION_LIMIT, 2)


def _follows_the_plant(_dt_s: float, _count: int) -> None:
    """A torque that depends on the plant's state within the cycle (the quick-stop ramp)."""
    return None


class VirtualCia402Drive(VirtualDrive):
    """A simulated CiA 402 servo drive on plant axis `axis` (name or index).

    od_path: the device's EDS or DCF (default: the plain CiA 402 servo drive EDS).
    increments_per_rev: encoder quadrature counts per motor revolution.
    rated_torque_nm: motor rated torque (N m) to store in 0x6076, in its unit (mN m, as
    CiA 402 has it); None keeps the file's.
    gains: servo gains; default tuned for `nominal_inertia_kg_m2` (kg m^2).
    power_on_position_rad: the position actual (rad) the drive shows at every power-on,
    wherever its plant axis stands: 0 for an incremental encoder, else what an absolute
    encoder reads there (a drive that does not power up at zero).
    home_switch_sensor: the plant sensor (> 0.5: active) wired to the drive's home-switch
    input, for homing methods 19-22; None: no switch.
    """

    kind: ClassVar[str] = "cia402"
    rated_torque_unit_micro_nm: ClassVar[int] = 1000
    """vendor: micro-N m per unit of 0x6076 (CiA 402: mN m)."""
    homing_methods: ClassVar[frozenset[int]] = Homing.METHODS
    """vendor: the values of 0x6098 the drive accepts."""

    def __init__(self, node_id: int, axis: str | int = 0, *,
                 od_path: str | Path = CIA402_EDS_PATH, increments_per_rev: int = 4096,
                 rated_torque_nm: float | None = None,
                 gains: LoopGains | None = None,
                 nominal_inertia_kg_m2: float = 1.0e-5,
                 power_on_position_rad: float = 0.0,
                 home_switch_sensor: str | None = None) -> None:
        super().__init__(SlaveNode(node_id, load_od(od_path, node_id)))
        self.axis_ref = axis
        self.power_on_position_rad = power_on_position_rad
        self.home_switch_sensor = home_switch_sensor
        self.plant: Plant
        self.axis: int  # plant axis index, resolved by bind()
        self.velocity_rad_s: Callable[[], float] = self._unbound
        """Velocity actual of the motor shaft (rad/s): the plant's reading, bound by bind()."""
        self.increments_per_rev = increments_per_rev
        self._half_span_rad = 2.0 * math.pi * (1 << 31) / increments_per_rev  # 2^31 counts
        store = self.node.store
        if rated_torque_nm is not None:
            store.commission(MOTOR_RATED_TORQUE, 0,
                             round(rated_torque_nm * 1e6 / self.rated_torque_unit_micro_nm))
        self.units = self._drive_units()
        self.loops = ServoLoops(gains or LoopGains.for_inertia(nominal_inertia_kg_m2), 0.0)
        self.state = State.NOT_READY_TO_SWITCH_ON
        self._powered = False
        self._state_word = 0
        self.zero_rad = 0.0
        self._drive_torque(self._no_torque, self._no_torque_steps)
        self.supported_modes = frozenset(
            m for m in modes_from_bits(store.integer(SUPPORTED_DRIVE_MODES))
            if m in MODE_CLASSES)
        self._modes: dict[int, OperatingMode] = {}
        self._mode: OperatingMode  # chosen at power-on, once the plant is bound
        self._quick_stop = VelocityRamp(0.0, 0.0, 1.0, 1.0)
        self._status_slot = store.entry(STATUSWORD, 0).slot
        self._position_slot = store.entry(POSITION_ACTUAL_VALUE, 0).slot
        self._velocity_slot = store.entry(VELOCITY_ACTUAL_VALUE, 0).slot
        self._torque_slot = store.entry(TORQUE_ACTUAL_VALUE, 0).slot
        store.on_write(CONTROLWORD, 0, self._controlword_written)
        store.on_write(MODES_OF_OPERATION, 0, self._mode_written)
        store.on_write(MOTOR_RATED_TORQUE, 0, self._torque_scale_written)
        if store.has(MAX_TORQUE):
            store.on_write(MAX_TORQUE, 0, self._torque_scale_written)
        if store.has(HOMING_METHOD):
            store.on_write(HOMING_METHOD, 0, self._homing_method_written)
        self.node.application_reset = self._power_on
        self.node.connection_lost = self._connection_lost

    @property
    def store(self) -> ObjectStore:
        """The drive's object dictionary."""
        return self.node.store

    # --- vendor ---------------------------------------------------------------------------

    def create_mode(self, mode: Mode) -> OperatingMode:
        """vendor: a fresh mode object of `mode` (one of `supported_modes`) hosted by this
        drive; called at every power-on."""
        return MODE_CLASSES[mode](self)

    def _torque_limit_without_max_torque_nm(self) -> float:
        """vendor: the torque limit of a dictionary without 0x6072: twice the rated torque."""
        return 2.0 * self.units.rated_torque_nm

    def accepted_target(self, increments: int) -> int | None:
        """CiA 402: a target beyond the software position limits 0x607D is limited to them."""
        limits = self._software_limits()
        if limits is None:
            return increments
        low, high = limits
        return min(max(increments, low), high)

    # --- plant side ---------------------------------------------------------------------

    def bind(self, plant: Plant) -> None:
        """Attach to the plant axis named or numbered by `axis`."""
        self.plant = plant
        ref = self.axis_ref
        axis = plant.axes.index(ref) if isinstance(ref, str) and ref in plant.axes else ref
        if not isinstance(axis, int) or not 0 <= axis < len(plant.axes):
            raise ValueError(f"node {self.node.node_id}: plant has no axis {ref!r} "
                             f"(axes: {', '.join(plant.axes)})")
        self.axis = axis
        self._position = plant.axis_position_rad
        self.velocity_rad_s = partial(plant.axis_velocity_rad_s, axis)  # C call: hot path
        sensor = self.home_switch_sensor
        if sensor is not None and sensor not in plant.sensor_names:
            raise ValueError(f"node {self.node.node_id}: plant has no home switch {sensor!r}")

    def _unbound(self) -> float:
        raise RuntimeError(f"node {self.node.node_id}: not bound to a plant")

    def position_rad(self) -> float:
        """Position actual in the drive's frame (rad of the motor shaft)."""
        return self._position(self.axis) - self.zero_rad

    def home_switch(self) -> bool | None:
        """The home switch's state (True: active), None when none is wired."""
        sensor = self.home_switch_sensor
        return None if sensor is None else self.plant.read_sensor(sensor) > 0.5

    def set_position(self, position_rad: float) -> float:
        """Redefine the current position as `position_rad` (homing); returns the frame shift."""
        shift = self.position_rad() - position_rad
        self.zero_rad += shift
        return shift

    def _drive_torque(self, per_substep: Callable[[float], float],
                      per_cycle: Callable[[float, int], list[float] | None]) -> None:
        """What drives the motor: `torque_nm(dt_s)` per substep, and `torque_steps(dt_s, count)`
        for a whole cycle's substeps in one call where the torque does not follow the plant
        within the cycle (None where it does: the plant must then be stepped one at a time)."""
        self.torque_nm = per_substep
        self.torque_steps = per_cycle

    def _no_torque(self, _dt_s: float) -> float:
        return 0.0

    def _no_torque_steps(self, _dt_s: float, count: int) -> list[float]:
        return [0.0] * count

    def _quick_stop_torque(self, dt_s: float) -> float:
        return self.loops.velocity(dt_s, self._quick_stop.advance(dt_s), self.velocity_rad_s())

    def begin_cycle(self, dt_s: float) -> None:
        """Hand the new set-points to the active mode."""
        if self.state is State.OPERATION_ENABLED:
            self._mode.begin_cycle(dt_s)

    def end_cycle(self) -> None:
        """Actual values, mode checks, quick-stop completion and the statusword."""
        if self.state is State.OPERATION_ENABLED:
            self._mode.end_cycle()
        elif self.state is State.QUICK_STOP_ACTIVE and self._halted() and \
                self._quick_stop_option() in _QUICK_STOP_TO_DISABLED:
            self._enter(State.SWITCH_ON_DISABLED)
        units, values = self.units, self.node.store.values
        values[self._position_slot] = self._position_increments(self.position_rad())
        values[self._velocity_slot] = units.rad_s_to_rpm(self.velocity_rad_s(),
                                                         VELOCITY_ACTUAL_VALUE)
        values[self._torque_slot] = units.nm_to_permille(self.loops.torque_nm,
                                                         TORQUE_ACTUAL_VALUE)
        self._update_status()

    def _position_increments(self, position_rad: float) -> int:
        """0x6064: the increment count wraps round the INTEGER32 range like the device's."""
        half_span_rad = self._half_span_rad
        if abs(position_rad) >= half_span_rad:
            position_rad = (position_rad + half_span_rad) % (2 * half_span_rad) - half_span_rad
        return self.units.rad_to_increments(position_rad, POSITION_ACTUAL_VALUE)

    # --- CiA 402 --------------------------------------------------------------------------

    def _drive_units(self) -> DriveUnits:
        rated_uNm = self.node.store.integer(MOTOR_RATED_TORQUE) * self.rated_torque_unit_micro_nm
        return DriveUnits(self.increments_per_rev, rated_uNm)

    def _power_on(self) -> None:
        """Power-on (NMT reset node): dictionary already restored; drive state follows."""
        store = self.node.store
        self.units = self._drive_units()
        self.loops.limit_nm = self._max_torque_nm()
        self.loops.reset()
        self.zero_rad = self._position(self.axis) - self.power_on_position_rad
        self._modes = {mode: self.create_mode(mode) for mode in self.supported_modes}
        self._select_mode(store.integer(MODES_OF_OPERATION))
        self.state = State.NOT_READY_TO_SWITCH_ON
        self._enter(next_state(self.state, 0, 0))
        self.end_cycle()

    def _select_mode(self, mode: int) -> None:
        known = mode in self._modes
        self._mode = self._modes[mode] if known else NoMode(self)
        self.node.store.set(MODES_OF_OPERATION_DISPLAY, 0, mode if known else 0)

    def _max_torque_nm(self) -> float:
        """Torque limit: 0x6072 (per-mille of rated), else the vendor's."""
        store = self.node.store
        if store.has(MAX_TORQUE):
            return self.units.permille_to_nm(store.integer(MAX_TORQUE))
        return self._torque_limit_without_max_torque_nm()

    def _software_limits(self) -> tuple[int, int] | None:
        """0x607D min and max (increments); None without them or when they are off (min >=
        max: an EPOS4 ships 0, 0)."""
        store = self.node.store
        if not store.has(*_LIMIT_MAX):
            return None
        low, high = store.integer(*_LIMIT_MIN), store.integer(*_LIMIT_MAX)
        return (low, high) if low < high else None

    def _quick_stop_option(self) -> int:
        store = self.node.store
        return store.integer(QUICK_STOP_OPTION_CODE) if store.has(QUICK_STOP_OPTION_CODE) \
            else _QUICK_STOP_OPTION_DEFAULT

    def _controlword_written(self, controlword: Value, previous: Value) -> None:
        if controlword == previous:  # a command repeated (every RPDO) changes nothing
            return
        word, before = integer(controlword), integer(previous)
        self._enter(next_state(self.state, word, before))
        if self.state is State.OPERATION_ENABLED:
            self._mode.controlword(word, before)
        self._update_status()

    def _mode_written(self, mode: Value, _previous: Value) -> None:
        if mode not in self._modes:
            raise ObjectAccessError(SdoAbortCode.VALUE_RANGE_EXCEEDED, f"mode {mode!r} unsupported")
        self._select_mode(integer(mode))
        if self.state is State.OPERATION_ENABLED:
            self._mode.start()
            self._drive_torque(self._mode.torque_nm, self._mode.torque_steps)
        self._update_status()

    def _torque_scale_written(self, _value: Value, _previous: Value) -> None:
        if self.node.store.integer(MOTOR_RATED_TORQUE) <= 0:
            raise ObjectAccessError(SdoAbortCode.VALUE_TOO_LOW, "motor rated torque must be > 0")
        self.units = self._drive_units()
        self.loops.limit_nm = self._max_torque_nm()

    def _homing_method_written(self, method: Value, _previous: Value) -> None:
        if method not in self.homing_methods:
            raise ObjectAccessError(SdoAbortCode.VALUE_RANGE_EXCEEDED,
                                    f"homing method {method!r}")

    def _enter(self, state: State) -> None:
        """Take the drive into `state` with its effect on the power stage and the torque."""
        old = self.state
        if state is old:
            return
        self.state = state
        self._powered = state in _POWERED
        self._state_word = statusword_for(state, Statusword.REMOTE | (
            Statusword.VOLTAGE_ENABLED if self._powered else 0))
        if state is State.OPERATION_ENABLED:
            if old is not State.QUICK_STOP_ACTIVE:
                self.loops.reset()
            self._mode.start()
            self._drive_torque(self._mode.torque_nm, self._mode.torque_steps)
        elif state is State.QUICK_STOP_ACTIVE:
            self._begin_quick_stop()
        else:
            self.loops.reset()
            self._drive_torque(self._no_torque, self._no_torque_steps)
        if state is State.FAULT_REACTION_ACTIVE:
            self._enter(next_state(state, 0, 0))
        if old is State.FAULT and state is State.SWITCH_ON_DISABLED:
            self.node.emcy.clear()

    def _halted(self) -> bool:
        """The quick-stop ramp is done and the shaft stands still (below STANDSTILL_RAD_S)."""
        return self._quick_stop.done and abs(self.velocity_rad_s()) < STANDSTILL_RAD_S

    def _begin_quick_stop(self) -> None:
        option = self._quick_stop_option()
        if option == 0:
            self._enter(State.SWITCH_ON_DISABLED)
            return
        deceleration = PROFILE_DECELERATION if option in _QUICK_STOP_PROFILE_DECEL \
            else QUICK_STOP_DECELERATION
        decel = self.units.rpm_s_to_rad_s2(self.node.store.integer(deceleration))
        self._quick_stop = VelocityRamp(self.velocity_rad_s(), 0.0, decel, decel)
        self._drive_torque(self._quick_stop_torque, _follows_the_plant)

    def _connection_lost(self, error_code: int | None) -> None:
        """The master is gone (heartbeat timeout: `error_code`, NMT stop: None): the EMCY,
        then what 0x6007 says - 0 nothing, 1 fault, 2 disable voltage, 3 quick stop (braking
        and then as 0x605A says), as a real drive does by itself."""
        store = self.node.store
        option = (store.integer(ABORT_CONNECTION_OPTION_CODE)
                  if store.has(ABORT_CONNECTION_OPTION_CODE) else _ABORT_CONNECTION_DEFAULT)
        if option == 1:
            self.raise_fault(COMMUNICATION_ERROR if error_code is None else error_code)
            return
        if error_code is not None:
            self.node.emcy.signal(error_code)
        command = _ABORT_COMMANDS.get(option)
        if command is not None:
            self._enter(next_state(self.state, command, Controlword.ENABLE_OPERATION))
            self._update_status()

    def raise_fault(self, error_code: int) -> None:
        """A fault condition: EMCY with `error_code`, then FAULT with the power stage off.
        A fault already shown (FAULT with the same 0x603F) is not signalled again."""
        store = self.node.store
        if self.state is State.FAULT and store.has(ERROR_CODE) and \
                store.get(ERROR_CODE) == error_code:
            return
        self.node.emcy.signal(error_code)
        if self.state is not State.FAULT:
            self._enter(next_state(self.state, 0, 0, fault=True))
        self._update_status()

    def _update_status(self) -> None:
        """Statusword: the state's word (kept by _enter) with the live bits or-ed in."""
        word = self._state_word
        if self._powered:
            if self.loops.limited:
                word |= Statusword.INTERNAL_LIMIT
            if self.state is State.OPERATION_ENABLED:
                word |= self._mode.status_bits
            elif self._halted():
                word |= Statusword.TARGET_REACHED
        self.node.store.values[self._status_slot] = word
