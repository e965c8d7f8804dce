"""The EPOS4's current-threshold homing methods on top of the CiA 402 homing mode.

Methods -3 / -4 ("current threshold positive / negative speed") run at the switch-search
speed 0x6099:01 (ramped with 0x609A) until the motor current reaches the threshold 0x30B2
against a hard stop, back off by the home offset move distance 0x30B1 at the zero-search speed
0x6099:02, and set the position there to the home position 0x30B0, which an EPOS4 uses
instead of the home offset 0x607C. The current is the torque demand over the torque constant
0x3001:05. Methods -1 / -2 (the same, then on to the encoder's index pulse) are not offered:
the plants model no index pulse.
"""

from __future__ import annotations

from typing import ClassVar, Protocol

from protocols.objects import (
    EPOS4_CURRENT_THRESHOLD_HOMING,
    EPOS4_HOME_OFFSET_MOVE_DISTANCE,
    EPOS4_HOME_POSITION,
    EPOS4_TORQUE_CONSTANT,
    HOMING_ACCELERATION,
    HOMING_SPEEDS,
)
from sim.cia402.drive_host import DriveHost
from sim.cia402.homing import Homing
from sim.cia402.profiles import TrapezoidProfile, VelocityRamp

_SEARCH_DIRECTION = {-3: 1.0, -4: -1.0}
_SWITCH_SEARCH_SPEED = (HOMING_SPEEDS, 1)
_ZERO_SEARCH_SPEED = (HOMING_SPEEDS, 2)


class Epos4Host(DriveHost, Protocol):
    """An EPOS4 drive as its homing sees it: a DriveHost with the motor data the homing
    threshold falls back on when the dictionary lacks 0x3001:05 or 0x30B2."""

    @property
    def torque_constant_nm_per_a(self) -> float:
        """Motor torque constant (N m/A)."""
        ...

    @property
    def homing_current_threshold_ma(self) -> int:
        """Current threshold of the current-threshold homing methods (mA)."""
        ...


class CurrentThresholdHoming(Homing):
    """CiA 402 homing plus the EPOS4 current-threshold methods (see the module docstring)."""

    METHODS: ClassVar[frozenset[int]] = Homing.METHODS | frozenset(_SEARCH_DIRECTION)

    def __init__(self, host: Epos4Host) -> None:
        super().__init__(host)
        self._motor = host
        self._backing_off = False
        self._direction = 1.0
        self._threshold_nm = 0.0
        self._ramp = VelocityRamp(0.0, 0.0, 1.0, 1.0)

    def _value(self, index: int, sub: int, default: int) -> int:
        store = self.store
        return store.integer(index, sub) if store.has(index, sub) else default

    def search(self, method: int) -> bool:
        """Methods -3 / -4: ramp towards the hard stop."""
        if method not in _SEARCH_DIRECTION:
            return False
        units, motor = self.host.units, self._motor
        self._direction = _SEARCH_DIRECTION[method]
        kt_uNm_per_A = self._value(*EPOS4_TORQUE_CONSTANT, 0)
        kt_nm_per_a = kt_uNm_per_A * 1e-6 if kt_uNm_per_A else motor.torque_constant_nm_per_a
        threshold_ma = self._value(EPOS4_CURRENT_THRESHOLD_HOMING, 0,
                                   motor.homing_current_threshold_ma)
        self._threshold_nm = kt_nm_per_a * threshold_ma * 1e-3
        accel = units.rpm_s_to_rad_s2(self.store.integer(HOMING_ACCELERATION))
        speed = units.rpm_to_rad_s(self.store.integer(*_SWITCH_SEARCH_SPEED))
        self._ramp = VelocityRamp(self._velocity_rad_s(), self._direction * speed, accel,
                                  accel)
        self._backing_off = False
        return True

    def home_position_increments(self) -> int:
        """EPOS4: the home position 0x30B0 (0 without it)."""
        return self._value(EPOS4_HOME_POSITION, 0, 0)

    def torque_nm(self, dt_s: float) -> float:
        if self.searching and self.switch_search is None and not self._backing_off:
            return self.loops.velocity(dt_s, self._ramp.advance(dt_s), self._velocity_rad_s())
        return super().torque_nm(dt_s)

    def end_cycle(self) -> None:
        if self.searching and self.switch_search is None:
            if not self._backing_off:
                if abs(self.loops.demand_nm) >= self._threshold_nm:
                    self._back_off()
            elif not self.moving:
                self.home_found()
        super().end_cycle()

    def _back_off(self) -> None:
        units = self.host.units
        here = self._position_rad()
        distance = units.increments_to_rad(abs(self._value(EPOS4_HOME_OFFSET_MOVE_DISTANCE, 0,
                                                           0)))
        self.hold(here)
        if distance == 0.0:
            self.home_found()
            return
        accel = units.rpm_s_to_rad_s2(self.store.integer(HOMING_ACCELERATION))
        self.follow(TrapezoidProfile(here, 0.0, here - self._direction * distance,
                                     units.rpm_to_rad_s(self.store.integer(*_ZERO_SEARCH_SPEED)),
                                     accel, accel))
        self._backing_off = True
