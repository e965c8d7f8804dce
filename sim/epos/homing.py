"""HMM (homing mode 6) of the virtual EPOS drive.

Methods 37 and 35 take the current position as home. Methods -3 / -4 (EPOS4 "current
threshold positive / negative speed") run at the switch-search speed 0x6099:01 (ramped with
0x609A) until the motor current reaches the threshold 0x30B2 against a hard stop, back off by
the home offset move distance 0x30B1 at the zero-search speed 0x6099:02, and set the position
there to the home position 0x30B0. Bit 4 starts homing on its rising edge; dropping it or
setting halt (bit 8) interrupts. Statusword bits 12 / 10 as CiA 402 codes them.
"""

from __future__ import annotations

import enum
from typing import TYPE_CHECKING

from protocols.cia402 import Controlword, Statusword
from sim.epos.modes import ProfileFollower
from sim.epos.profiles import TrapezoidProfile, VelocityRamp

if TYPE_CHECKING:
    from sim.epos.drive import EposDrive

HOMING_METHODS = frozenset({37, 35, -3, -4})
_SEARCH_DIRECTION = {-3: 1.0, -4: -1.0}
_CURRENT_THRESHOLD_MA = 0x30B2
_HOME_POSITION = 0x30B0
_HOME_OFFSET_MOVE = 0x30B1
_TORQUE_CONSTANT = (0x3001, 5)  # EPOS4 motor data, micro-N m per A


class _Phase(enum.Enum):
    IDLE = "not started or interrupted"
    SEARCH = "searching the hard stop"
    BACK_OFF = "moving off the hard stop"
    DONE = "homing attained"


class Homing(ProfileFollower):
    """Homing by current position or current threshold (see the module docstring)."""

    def __init__(self, drive: EposDrive) -> None:
        super().__init__(drive)
        self._phase = _Phase.IDLE
        self._direction = 1.0
        self._threshold_nm = 0.0
        self._ramp = VelocityRamp(0.0, 0.0, 1.0, 1.0)

    def start(self) -> None:
        self._demand_rad = self.drive.position_rad()
        self._profile = None
        if self._phase is not _Phase.DONE:
            self._phase = _Phase.IDLE
        self._update_bits()

    def _value(self, index: int, sub: int, default: int) -> int:
        store = self.drive.node.store
        return store.get(index, sub) if store.has(index, sub) else default

    def controlword(self, controlword: int, previous: int) -> None:
        start = Controlword.HOMING_START
        if controlword & ~previous & start and not controlword & Controlword.HALT:
            self._begin(self.drive.node.store.get(0x6098))
        elif self._phase in (_Phase.SEARCH, _Phase.BACK_OFF) and (
                not controlword & start or controlword & Controlword.HALT):
            self._phase, self._profile = _Phase.IDLE, None
            self._demand_rad = self.drive.position_rad()
        self._update_bits()

    def _begin(self, method: int) -> None:
        self._demand_rad = self.drive.position_rad()
        if method not in _SEARCH_DIRECTION:
            self._finish()
            return
        drive, units = self.drive, self.drive.units
        store = drive.node.store
        self._direction = _SEARCH_DIRECTION[method]
        kt_uNm_per_A = self._value(*_TORQUE_CONSTANT, 0)
        kt_nm_per_a = kt_uNm_per_A * 1e-6 if kt_uNm_per_A else drive.torque_constant_nm_per_a
        threshold_ma = self._value(_CURRENT_THRESHOLD_MA, 0, drive.homing_current_threshold_ma)
        self._threshold_nm = kt_nm_per_a * threshold_ma * 1e-3
        accel = units.rpm_s_to_rad_s2(store.get(0x609A))
        speed = units.rpm_to_rad_s(store.get(0x6099, 1))
        self._ramp = VelocityRamp(self._velocity(self._axis), self._direction * speed, accel,
                                  accel)
        self._phase = _Phase.SEARCH

    def _finish(self) -> None:
        self._demand_rad -= self.drive.set_position(
            self.drive.units.increments_to_rad(self._value(_HOME_POSITION, 0, 0)))
        self._phase, self._profile = _Phase.DONE, None

    def torque_nm(self, dt_s: float) -> float:
        if self._phase is _Phase.SEARCH:
            return self.loops.velocity(dt_s, self._ramp.advance(dt_s), self._velocity(self._axis))
        return self.follow_profile(dt_s)

    def end_cycle(self) -> None:
        if self._phase is _Phase.SEARCH and abs(self.loops.demand_nm) >= self._threshold_nm:
            self._back_off()
        elif self._phase is _Phase.BACK_OFF and self._profile is not None and self._profile.done:
            self._finish()
        self._update_bits()

    def _back_off(self) -> None:
        drive, units = self.drive, self.drive.units
        store = drive.node.store
        here = drive.position_rad()
        distance = units.increments_to_rad(abs(self._value(_HOME_OFFSET_MOVE, 0, 0)))
        self._demand_rad = here
        if distance == 0.0:
            self._finish()
            return
        accel = units.rpm_s_to_rad_s2(store.get(0x609A))
        self._profile = TrapezoidProfile(here, 0.0, here - self._direction * distance,
                                         units.rpm_to_rad_s(store.get(0x6099, 2)), accel, accel)
        self._phase = _Phase.BACK_OFF

    def _update_bits(self) -> None:
        phase = self._phase
        if phase is _Phase.DONE:
            self.status_bits = Statusword.HOMING_ATTAINED | Statusword.TARGET_REACHED
        elif phase is _Phase.IDLE:
            self.status_bits = Statusword.TARGET_REACHED
        else:
            self.status_bits = 0
