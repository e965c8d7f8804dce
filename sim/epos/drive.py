"""EPOS4-style virtual drive: CiA 402 state machine and modes on the slave engine.

The controlword acts the moment it is written (SDO, or an RPDO when it is applied); the
statusword follows at once. Every substep the active mode's torque law runs the servo
loops against the plant axis; a drive that is not enabled applies zero torque. Actual values
(0x6064 increments, 0x606C rpm, 0x6077 per-mille) are refreshed once per cycle through
protocols.units.
"""

from __future__ import annotations

import math
from pathlib import Path

from protocols.cia402 import Mode, State, Statusword, modes_from_bits, next_state, statusword_for
from protocols.od import EPOS4_EDS_PATH, load_od
from protocols.sdo import SdoAbortCode
from protocols.units import DriveUnits
from sim.canopen.od_store import SdoAbortError, Value
from sim.canopen.slave import SlaveNode
from sim.epos.homing import HOMING_METHODS, Homing
from sim.epos.modes import (
    CyclicPosition,
    CyclicTorque,
    CyclicVelocity,
    NoMode,
    OperatingMode,
    ProfilePosition,
    ProfileVelocity,
)
from sim.epos.profiles import VelocityRamp
from sim.epos.servo_loops import LoopGains, ServoLoops
from sim.plant import Plant
from sim.virtual_device import VirtualDrive

MODE_CLASSES: dict[Mode, type[OperatingMode]] = {
    Mode.PPM: ProfilePosition, Mode.PVM: ProfileVelocity, Mode.HMM: Homing,
    Mode.CSP: CyclicPosition, Mode.CSV: CyclicVelocity, Mode.CST: CyclicTorque,
}
_POWERED = frozenset({State.OPERATION_ENABLED, State.QUICK_STOP_ACTIVE,
                      State.FAULT_REACTION_ACTIVE})
_OUTPUT_CURRENT_LIMIT = (0x3001, 2)  # EPOS4 motor data (mA), used when 0x6072 is absent
_NOMINAL_CURRENT = (0x3001, 1)
_QUICK_STOP_TO_DISABLED = frozenset({0, 1, 2, 3, 4})  # 0x605A: others stay in QUICK STOP
_QUICK_STOP_PROFILE_DECEL = frozenset({1, 5})  # 0x605A: brake with 0x6084 instead of 0x6085


class EposDrive(VirtualDrive):
    """A virtual EPOS4 on plant axis `axis` (name or index).

    increments_per_rev: encoder quadrature counts per motor revolution.
    rated_torque_uNm: stored motor rated torque 0x6076 (micro-N m); None keeps the file's.
    gains: servo gains; default tuned for `nominal_inertia_kg_m2` (kg m^2).
    torque_constant_nm_per_a, homing_current_threshold_ma: motor data the homing threshold
    uses when the dictionary lacks 0x3001:05 / 0x30B2.
    """

    kind = "epos4"

    def __init__(self, node_id: int, axis: str | int = 0, *,
                 od_path: str | Path = EPOS4_EDS_PATH, increments_per_rev: int = 4096,
                 rated_torque_uNm: int | None = None,
                 gains: LoopGains | None = None, nominal_inertia_kg_m2: float = 1.0e-5,
                 torque_constant_nm_per_a: float = 0.1,
                 homing_current_threshold_ma: int = 500) -> None:
        super().__init__(SlaveNode(node_id, load_od(od_path, node_id)))
        self.axis_ref = axis
        self.plant: Plant
        self.axis: int  # plant axis index, resolved by bind()
        self.increments_per_rev = increments_per_rev
        self._half_span_rad = 2.0 * math.pi * (1 << 31) / increments_per_rev  # 2^31 counts
        self.torque_constant_nm_per_a = torque_constant_nm_per_a
        self.homing_current_threshold_ma = homing_current_threshold_ma
        store = self.node.store
        if rated_torque_uNm is not None:
            store.commission(0x6076, 0, rated_torque_uNm)
        self.units = DriveUnits(increments_per_rev, int(store.get(0x6076)))
        self.loops = ServoLoops(gains or LoopGains.for_inertia(nominal_inertia_kg_m2), 0.0)
        self.state = State.NOT_READY_TO_SWITCH_ON
        self._powered = False
        self._state_word = 0
        self.zero_rad = 0.0
        self.torque_nm = self._no_torque
        self.supported_modes = frozenset(
            m for m in modes_from_bits(int(store.get(0x6502))) if m in MODE_CLASSES)
        self._modes: dict[int, OperatingMode] = {}
        self._mode: OperatingMode  # chosen at power-on, once the plant is bound
        self._quick_stop = VelocityRamp(0.0, 0.0, 1.0, 1.0)
        self._status_slot = store.entry(0x6041, 0).slot
        self._position_slot = store.entry(0x6064, 0).slot
        self._velocity_slot = store.entry(0x606C, 0).slot
        self._torque_slot = store.entry(0x6077, 0).slot
        store.on_write(0x6040, 0, self._controlword_written)
        store.on_write(0x6060, 0, self._mode_written)
        store.on_write(0x6076, 0, self._torque_scale_written)
        if store.has(0x6072):
            store.on_write(0x6072, 0, self._torque_scale_written)
        if store.has(0x6098):
            store.on_write(0x6098, 0, self._homing_method_written)
        self.node.application_reset = self._power_on

    # --- plant side ---------------------------------------------------------------------

    def bind(self, plant: Plant) -> None:
        """Attach to the plant axis named or numbered by `axis`."""
        self.plant = plant
        ref = self.axis_ref
        axis = plant.axes.index(ref) if ref in plant.axes else ref
        if not isinstance(axis, int) or not 0 <= axis < len(plant.axes):
            raise ValueError(f"node {self.node.node_id}: plant has no axis {ref!r} "
                             f"(axes: {', '.join(plant.axes)})")
        self.axis = axis
        self._position = plant.axis_position_rad
        self._velocity = plant.axis_velocity_rad_s

    def position_rad(self) -> float:
        """Position actual in the drive's frame (rad of the motor shaft)."""
        return self._position(self.axis) - self.zero_rad

    def set_position(self, position_rad: float) -> float:
        """Redefine the current position as `position_rad` (homing); returns the frame shift."""
        shift = self.position_rad() - position_rad
        self.zero_rad += shift
        return shift

    def _no_torque(self, _dt_s: float) -> float:
        return 0.0

    def _quick_stop_torque(self, dt_s: float) -> float:
        return self.loops.velocity(dt_s, self._quick_stop.advance(dt_s),
                                   self._velocity(self.axis))

    def begin_cycle(self, dt_s: float) -> None:
        """Hand the new set-points to the active mode."""
        if self.state is State.OPERATION_ENABLED:
            self._mode.begin_cycle(dt_s)

    def end_cycle(self) -> None:
        """Actual values, mode checks, quick-stop completion and the statusword."""
        if self.state is State.OPERATION_ENABLED:
            self._mode.end_cycle()
        elif self.state is State.QUICK_STOP_ACTIVE and self._quick_stop.done and \
                self._quick_stop_option() in _QUICK_STOP_TO_DISABLED:
            self._enter(State.SWITCH_ON_DISABLED)
        units, values = self.units, self.node.store.values
        values[self._position_slot] = self._position_increments(self.position_rad())
        values[self._velocity_slot] = units.rad_s_to_rpm(self._velocity(self.axis), 0x606C)
        values[self._torque_slot] = units.nm_to_permille(self.loops.torque_nm, 0x6077)
        self._update_status()

    def _position_increments(self, position_rad: float) -> int:
        """0x6064: the increment count wraps round the INTEGER32 range like the device's."""
        half_span_rad = self._half_span_rad
        if abs(position_rad) >= half_span_rad:
            position_rad = (position_rad + half_span_rad) % (2 * half_span_rad) - half_span_rad
        return self.units.rad_to_increments(position_rad, 0x6064)

    # --- CiA 402 --------------------------------------------------------------------------

    def _power_on(self) -> None:
        """Power-on (NMT reset node): dictionary already restored; drive state follows."""
        store = self.node.store
        self.units = DriveUnits(self.increments_per_rev, int(store.get(0x6076)))
        self.loops.limit_nm = self._max_torque_nm()
        self.loops.reset()
        self.zero_rad = self._position(self.axis)
        self._modes = {mode: MODE_CLASSES[mode](self) for mode in self.supported_modes}
        self._select_mode(int(store.get(0x6060)))
        self.state = State.NOT_READY_TO_SWITCH_ON
        self._enter(next_state(self.state, 0, 0))
        self.end_cycle()

    def _select_mode(self, mode: int) -> None:
        known = mode in self._modes
        self._mode = self._modes[mode] if known else NoMode(self)
        self.node.store.set(0x6061, 0, mode if known else 0)

    def _max_torque_nm(self) -> float:
        """Torque limit: 0x6072 (per-mille of rated), else the EPOS4 output current limit
        relative to the nominal current (0x3001:02 / 0x3001:01), else twice the rated torque."""
        store, rated_nm = self.node.store, self.units.rated_torque_nm
        if store.has(0x6072):
            return self.units.permille_to_nm(int(store.get(0x6072)))
        if store.has(*_OUTPUT_CURRENT_LIMIT) and store.get(*_NOMINAL_CURRENT):
            return rated_nm * store.get(*_OUTPUT_CURRENT_LIMIT) / store.get(*_NOMINAL_CURRENT)
        return 2.0 * rated_nm

    def _quick_stop_option(self) -> int:
        store = self.node.store
        return int(store.get(0x605A)) if store.has(0x605A) else 2

    def _controlword_written(self, controlword: Value, previous: Value) -> None:
        if controlword == previous:  # a command repeated (every RPDO) changes nothing
            return
        self._enter(next_state(self.state, int(controlword), int(previous)))
        if self.state is State.OPERATION_ENABLED:
            self._mode.controlword(int(controlword), int(previous))
        self._update_status()

    def _mode_written(self, mode: Value, _previous: Value) -> None:
        if mode not in self._modes:
            raise SdoAbortError(SdoAbortCode.VALUE_RANGE_EXCEEDED, f"mode {mode} unsupported")
        self._select_mode(int(mode))
        if self.state is State.OPERATION_ENABLED:
            self._mode.start()
            self.torque_nm = self._mode.torque_nm
        self._update_status()

    def _torque_scale_written(self, _value: Value, _previous: Value) -> None:
        rated = int(self.node.store.get(0x6076))
        if rated <= 0:
            raise SdoAbortError(SdoAbortCode.VALUE_TOO_LOW, "motor rated torque must be > 0")
        self.units = DriveUnits(self.increments_per_rev, rated)
        self.loops.limit_nm = self._max_torque_nm()

    def _homing_method_written(self, method: Value, _previous: Value) -> None:
        if method not in HOMING_METHODS:
            raise SdoAbortError(SdoAbortCode.VALUE_RANGE_EXCEEDED, f"homing method {method}")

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
            self.torque_nm = self._mode.torque_nm
        elif state is State.QUICK_STOP_ACTIVE:
            self._begin_quick_stop()
        else:
            self.loops.reset()
            self.torque_nm = self._no_torque
        if state is State.FAULT_REACTION_ACTIVE:
            self._enter(next_state(state, 0, 0))
        if old is State.FAULT and state is State.SWITCH_ON_DISABLED:
            self.node.emcy.clear()

    def _begin_quick_stop(self) -> None:
        option = self._quick_stop_option()
        if option == 0:
            self._enter(State.SWITCH_ON_DISABLED)
            return
        store = self.node.store
        decel_rpm_s = store.get(0x6084 if option in _QUICK_STOP_PROFILE_DECEL else 0x6085)
        decel = self.units.rpm_s_to_rad_s2(int(decel_rpm_s))
        self._quick_stop = VelocityRamp(self._velocity(self.axis), 0.0, decel, decel)
        self.torque_nm = self._quick_stop_torque

    def raise_fault(self, error_code: int) -> None:
        """A fault condition: EMCY with `error_code`, then FAULT with the power stage off.
        A fault already shown (FAULT with the same 0x603F) is not signalled again."""
        store = self.node.store
        if self.state is State.FAULT and store.has(0x603F) and store.get(0x603F) == error_code:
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
            elif self._quick_stop.done:
                word |= Statusword.TARGET_REACHED
        self.node.store.values[self._status_slot] = word
