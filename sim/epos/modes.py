"""CiA 402 modes of operation of the virtual EPOS drive: CST, CSV, CSP, PVM and PPM.

Each mode turns the drive's set-point objects into a torque law for the plant substeps and
reports its mode-specific statusword bits (10 target reached, 12). A mode object lives as
long as its drive; `start` takes over the current motion without a jump.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from protocols.cia402 import Controlword, Statusword
from sim.epos.profiles import TrapezoidProfile, VelocityRamp

if TYPE_CHECKING:
    from sim.epos.drive import EposDrive

SOFTWARE_LIMIT_ERROR = 0x8A82
FOLLOWING_ERROR = 0x8611
_WINDOW_DISABLED = 0xFFFFFFFF


class OperatingMode:
    """Base of a mode: access to the drive, its plant axis and its dictionary."""

    def __init__(self, drive: EposDrive) -> None:
        self.drive = drive
        self.values = drive.node.store.values
        self.loops = drive.loops
        self.status_bits = 0
        self._position = drive.plant.axis_position_rad
        self._velocity = drive.plant.axis_velocity_rad_s
        self._axis = drive.axis
        self._following_window = self.slot(0x6065)

    def slot(self, index: int, sub: int = 0) -> int | None:
        """Store slot of an object, None when the dictionary lacks it (reads as 0)."""
        store = self.drive.node.store
        return store.entry(index, sub).slot if store.has(index, sub) else None

    def read(self, slot: int | None) -> int:
        """Value at a slot from `slot()`, 0 for a missing object."""
        return 0 if slot is None else self.values[slot]

    def start(self) -> None:
        """The drive enters OPERATION ENABLED in this mode, or switches to it while enabled."""

    def begin_cycle(self, dt_s: float) -> None:
        """Take over the set-points at the start of a cycle of `dt_s` seconds."""

    def end_cycle(self) -> None:
        """Checks and status bits after the plant has advanced."""

    def controlword(self, controlword: int, previous: int) -> None:
        """Mode-specific controlword bits (4, 5, 6, 8) of a write while enabled."""

    def torque_nm(self, dt_s: float) -> float:
        """Motor torque (N m) for the next substep of `dt_s` seconds."""
        raise NotImplementedError

    def check_following_error(self, error_rad: float) -> None:
        """Fault 0x8611 when |error| exceeds the following error window 0x6065."""
        if self._following_window is None:
            return
        window = self.values[self._following_window]
        if window != _WINDOW_DISABLED and \
                abs(error_rad) > self.drive.units.increments_to_rad(window):
            self.drive.raise_fault(FOLLOWING_ERROR)

    def within_limits(self, increments: int) -> bool:
        """False (and fault 0x8A82) for a target outside the software limits 0x607D.

        Limits with min >= max (the EPOS4 factory 0, 0) are off.
        """
        store = self.drive.node.store
        if not store.has(0x607D, 2):
            return True
        low, high = store.get(0x607D, 1), store.get(0x607D, 2)
        if low < high and not low <= increments <= high:
            self.drive.raise_fault(SOFTWARE_LIMIT_ERROR)
            return False
        return True


class ProfileFollower(OperatingMode):
    """A mode whose position loop tracks a trapezoidal profile, then holds its end (PPM, the
    moves of homing)."""

    def __init__(self, drive: EposDrive) -> None:
        super().__init__(drive)
        self._profile: TrapezoidProfile | None = None
        self._demand_rad = 0.0

    def follow_profile(self, dt_s: float) -> float:
        """Motor torque (N m) of the position loop on the profile advanced by `dt_s` (s), with
        its velocity as feed-forward; on the held demand once the profile is done or absent."""
        profile = self._profile
        feedforward = 0.0
        if profile is not None and not profile.done:
            profile.advance(dt_s)
            self._demand_rad = profile.position_rad
            feedforward = profile.velocity_rad_s
        return self.loops.position(dt_s, self._demand_rad,
                                   self._position(self._axis) - self.drive.zero_rad,
                                   self._velocity(self._axis), feedforward)


class NoMode(OperatingMode):
    """0x6060 holds no supported mode (a dictionary default): enabled, but no torque."""

    def torque_nm(self, dt_s: float) -> float:
        return 0.0


class CyclicTorque(OperatingMode):
    """CST: torque = target torque 0x6071 + torque offset 0x60B2 (per-mille of 0x6076)."""

    def __init__(self, drive: EposDrive) -> None:
        super().__init__(drive)
        self._target = self.slot(0x6071)
        self._offset = self.slot(0x60B2)
        self._demand_nm = 0.0

    def start(self) -> None:
        self._demand_nm = 0.0
        self.status_bits = Statusword.DRIVE_FOLLOWS

    def begin_cycle(self, dt_s: float) -> None:
        permille = self.values[self._target] + self.read(self._offset)
        self._demand_nm = self.drive.units.permille_to_nm(permille)

    def torque_nm(self, dt_s: float) -> float:
        return self.loops.torque(dt_s, self._demand_nm)


class CyclicVelocity(OperatingMode):
    """CSV: velocity loop on target velocity 0x60FF + offset 0x60B1, torque offset 0x60B2."""

    def __init__(self, drive: EposDrive) -> None:
        super().__init__(drive)
        self._target = self.slot(0x60FF)
        self._offset = self.slot(0x60B1)
        self._torque_offset = self.slot(0x60B2)
        self._demand_rad_s = 0.0
        self._feedforward_nm = 0.0

    def start(self) -> None:
        self._demand_rad_s = self._velocity(self._axis)
        self._feedforward_nm = 0.0
        self.status_bits = Statusword.DRIVE_FOLLOWS

    def begin_cycle(self, dt_s: float) -> None:
        units = self.drive.units
        self._demand_rad_s = units.rpm_to_rad_s(self.values[self._target]
                                                + self.read(self._offset))
        self._feedforward_nm = units.permille_to_nm(self.read(self._torque_offset))

    def torque_nm(self, dt_s: float) -> float:
        return self.loops.velocity(dt_s, self._demand_rad_s, self._velocity(self._axis),
                                   self._feedforward_nm)


class CyclicPosition(OperatingMode):
    """CSP: target position 0x607A, interpolated linearly over the cycle with the matching
    velocity feed-forward (+ 0x60B1), torque offset 0x60B2; following error and limits."""

    def __init__(self, drive: EposDrive) -> None:
        super().__init__(drive)
        self._target = self.slot(0x607A)
        self._velocity_offset = self.slot(0x60B1)
        self._torque_offset = self.slot(0x60B2)
        self._demand_rad = 0.0
        self._target_rad = 0.0
        self._slope_rad_s = 0.0
        self._offset_rad_s = 0.0
        self._feedforward_nm = 0.0

    def start(self) -> None:
        self._demand_rad = self._target_rad = self.drive.position_rad()
        self._slope_rad_s = self._offset_rad_s = self._feedforward_nm = 0.0
        self.status_bits = Statusword.DRIVE_FOLLOWS

    def begin_cycle(self, dt_s: float) -> None:
        increments = self.values[self._target]
        if not self.within_limits(increments):
            return
        units = self.drive.units
        target = units.increments_to_rad(increments)
        self._demand_rad = self._target_rad
        self._slope_rad_s = (target - self._target_rad) / dt_s
        self._target_rad = target
        self._offset_rad_s = units.rpm_to_rad_s(self.read(self._velocity_offset))
        self._feedforward_nm = units.permille_to_nm(self.read(self._torque_offset))

    def torque_nm(self, dt_s: float) -> float:
        slope = self._slope_rad_s
        self._demand_rad += slope * dt_s
        return self.loops.position(dt_s, self._demand_rad,
                                   self._position(self._axis) - self.drive.zero_rad,
                                   self._velocity(self._axis), slope + self._offset_rad_s,
                                   self._feedforward_nm)

    def end_cycle(self) -> None:
        self._demand_rad = self._target_rad
        self.check_following_error(self._target_rad - self.drive.position_rad())


class ProfileVelocity(OperatingMode):
    """PVM: ramp to target velocity 0x60FF with 0x6083 / 0x6084; halt (bit 8) ramps to 0."""

    def __init__(self, drive: EposDrive) -> None:
        super().__init__(drive)
        self._target = self.slot(0x60FF)
        self._ramp = VelocityRamp(0.0, 0.0, 1.0, 1.0)
        self._halted = False

    def start(self) -> None:
        v = self._velocity(self._axis)
        self._ramp = VelocityRamp(v, v, 1.0, 1.0)
        self._halted = False

    def controlword(self, controlword: int, previous: int) -> None:
        self._halted = bool(controlword & Controlword.HALT)

    def begin_cycle(self, dt_s: float) -> None:
        units, ramp = self.drive.units, self._ramp
        ramp.target_rad_s = 0.0 if self._halted else units.rpm_to_rad_s(self.values[self._target])
        ramp.accel_rad_s2 = units.rpm_s_to_rad_s2(self.drive.node.store.get(0x6083))
        ramp.decel_rad_s2 = units.rpm_s_to_rad_s2(self.drive.node.store.get(0x6084))

    def torque_nm(self, dt_s: float) -> float:
        return self.loops.velocity(dt_s, self._ramp.advance(dt_s), self._velocity(self._axis))

    def end_cycle(self) -> None:
        self.status_bits = Statusword.TARGET_REACHED if self._ramp.done else 0


class ProfilePosition(ProfileFollower):
    """PPM: trapezoidal moves to 0x607A (0x6081 limited by 0x607F, 0x6083, 0x6084).

    New set-point on the 0 -> 1 edge of bit 4 (acknowledged in statusword bit 12 until bit 4
    drops), bit 5 change immediately (else one set-point is buffered), bit 6 relative to the
    last target, bit 8 halt (brake with 0x6084, resume on release). Bit 10 target reached:
    the move is done and the position within the window 0x6067.
    """

    def __init__(self, drive: EposDrive) -> None:
        super().__init__(drive)
        self._target = self.slot(0x607A)
        self._window = self.slot(0x6067)
        self._pending_rad: float | None = None
        self._target_increments = 0
        self._target_rad = 0.0
        self._acknowledged = False
        self._halted = False

    def start(self) -> None:
        self._demand_rad = self._target_rad = self.drive.position_rad()
        self._target_increments = self.drive.units.rad_to_increments(self._target_rad)
        self._profile, self._pending_rad = None, None
        self._acknowledged = self._halted = False
        self.status_bits = Statusword.TARGET_REACHED

    def _move_to(self, target_rad: float) -> None:
        store, units = self.drive.node.store, self.drive.units
        speed_rpm = min(store.get(0x6081), store.get(0x607F)) if store.has(0x607F) \
            else store.get(0x6081)
        previous = self._profile
        velocity = previous.velocity_rad_s if previous is not None and not previous.done else 0.0
        self._profile = TrapezoidProfile(
            self._demand_rad, velocity, target_rad, units.rpm_to_rad_s(speed_rpm),
            units.rpm_s_to_rad_s2(store.get(0x6083)), units.rpm_s_to_rad_s2(store.get(0x6084)))

    def _halt(self) -> None:
        profile = self._profile
        if profile is None or profile.done:
            return
        v = profile.velocity_rad_s
        decel = self.drive.units.rpm_s_to_rad_s2(self.drive.node.store.get(0x6084))
        stop_rad = self._demand_rad + v * abs(v) / (2.0 * decel)
        self._profile = TrapezoidProfile(self._demand_rad, v, stop_rad, max(abs(v), 1e-9),
                                         decel, decel)

    def controlword(self, controlword: int, previous: int) -> None:
        halted = bool(controlword & Controlword.HALT)
        if halted and not self._halted:
            self._halt()
        elif self._halted and not halted:
            self._move_to(self._target_rad)
        self._halted = halted
        if controlword & ~previous & Controlword.NEW_SETPOINT:
            self._new_setpoint(controlword)
        elif not controlword & Controlword.NEW_SETPOINT:
            self._acknowledged = False
        self._update_bits()

    def _new_setpoint(self, controlword: int) -> None:
        increments = self.values[self._target]
        if controlword & Controlword.RELATIVE:
            increments += self._target_increments
        if not self.within_limits(increments):
            return
        target_rad = self.drive.units.increments_to_rad(increments)
        self._target_increments, self._acknowledged = increments, True
        profile = self._profile
        busy = profile is not None and not profile.done
        if busy and not controlword & Controlword.CHANGE_SET_IMMEDIATELY:
            self._pending_rad = target_rad
            return
        self._target_rad, self._pending_rad = target_rad, None
        if not self._halted:
            self._move_to(target_rad)

    def torque_nm(self, dt_s: float) -> float:
        return self.follow_profile(dt_s)

    def end_cycle(self) -> None:
        profile = self._profile
        if self._pending_rad is not None and (profile is None or profile.done):
            self._target_rad, self._pending_rad = self._pending_rad, None
            self._move_to(self._target_rad)
        self.check_following_error(self._demand_rad - self.drive.position_rad())
        self._update_bits()

    def _update_bits(self) -> None:
        profile = self._profile
        idle = (profile is None or profile.done) and self._pending_rad is None
        window = self.read(self._window) if self._window is not None else _WINDOW_DISABLED
        aim = self._demand_rad if self._halted else self._target_rad
        settled = window == _WINDOW_DISABLED or abs(aim - self.drive.position_rad()) \
            <= self.drive.units.increments_to_rad(window)
        self.status_bits = ((Statusword.TARGET_REACHED if idle and settled else 0)
                            | (Statusword.SETPOINT_ACKNOWLEDGE if self._acknowledged else 0))
