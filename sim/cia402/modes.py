"""CiA 402 modes of operation of a simulated drive: CST, CSV, CSP, PVM and PPM.

Each mode turns the drive's set-point objects into a torque law for the plant substeps and
reports its mode-specific statusword bits (10 target reached, 12). A mode object lives from
one power-on of its drive to the next; `start` takes over the current motion without a jump.
Modes reach the drive only through the DriveHost protocol.
"""

from __future__ import annotations

from protocols.cia402 import Controlword, Statusword
from protocols.objects import (
    FOLLOWING_ERROR_WINDOW,
    MAX_PROFILE_VELOCITY,
    POSITION_WINDOW,
    PROFILE_ACCELERATION,
    PROFILE_DECELERATION,
    PROFILE_VELOCITY,
    TARGET_POSITION,
    TARGET_TORQUE,
    TARGET_VELOCITY,
    TORQUE_OFFSET,
    VELOCITY_OFFSET,
)
from sim.cia402.drive_host import DriveHost
from sim.cia402.profiles import TrapezoidProfile, VelocityRamp

FOLLOWING_ERROR = 0x8611
"""EMCY / 0x603F code of a following error (CiA 402)."""
_WINDOW_DISABLED = 0xFFFFFFFF


class OperatingMode:
    """Base of a mode: its drive (`host`), the servo loops and reads of the dictionary."""

    def __init__(self, host: DriveHost) -> None:
        self.host = host
        self.store = host.store
        self.loops = host.loops
        self.status_bits = 0
        self._position_rad = host.position_rad
        self._velocity_rad_s = host.velocity_rad_s
        self._following_window = self.slot(FOLLOWING_ERROR_WINDOW)

    def slot(self, index: int, sub: int = 0) -> int | None:
        """Store slot of an optional object, None when the dictionary lacks it (reads as 0)."""
        store = self.store
        return store.entry(index, sub).slot if store.has(index, sub) else None

    def required_slot(self, index: int, sub: int = 0) -> int:
        """Store slot of an object the mode cannot run without."""
        if not self.store.has(index, sub):
            raise ValueError(f"{type(self).__name__} needs object 0x{index:04X}:{sub:02X}, "
                             "which the drive's dictionary lacks")
        return self.store.entry(index, sub).slot

    def read(self, slot: int | None) -> int:
        """Value at a slot from `slot()`, 0 for a missing object."""
        return 0 if slot is None else self.store.integer_at(slot)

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

    def torque_steps(self, dt_s: float, count: int) -> list[float] | None:
        """The motor torques (N m) of the cycle's `count` substeps of `dt_s` seconds in one
        call, the same values as `count` calls of torque_nm; None where the torque follows
        the plant's position or speed within the cycle (a closed loop in the drive)."""
        return None

    def check_following_error(self, error_rad: float) -> None:
        """Fault 0x8611 when |error| exceeds the following error window 0x6065."""
        if self._following_window is None:
            return
        window = self.store.integer_at(self._following_window)
        if window != _WINDOW_DISABLED and \
                abs(error_rad) > self.host.units.increments_to_rad(window):
            self.host.raise_fault(FOLLOWING_ERROR)


class ProfileFollower(OperatingMode):
    """A mode whose position loop tracks a trapezoidal profile, then holds its end (PPM, the
    moves of homing)."""

    def __init__(self, host: DriveHost) -> None:
        super().__init__(host)
        self._profile: TrapezoidProfile | None = None
        self._demand_rad = 0.0

    @property
    def demand_rad(self) -> float:
        """Position demand (rad, drive frame): on the profile, or held."""
        return self._demand_rad

    @property
    def moving(self) -> bool:
        """True while a profile is being followed."""
        return self._profile is not None and not self._profile.done

    def hold(self, position_rad: float) -> None:
        """Drop any profile and hold `position_rad` (drive frame)."""
        self._profile = None
        self._demand_rad = position_rad

    def follow(self, profile: TrapezoidProfile) -> None:
        """Follow `profile` from the next substep on."""
        self._profile = profile

    def follow_profile(self, dt_s: float) -> float:
        """Motor torque (N m) of the position loop on the profile advanced by `dt_s` (s), with
        its velocity as feed-forward; on the held demand once the profile is done or absent."""
        profile = self._profile
        feedforward = 0.0
        if profile is not None and not profile.done:
            profile.advance(dt_s)
            self._demand_rad = profile.position_rad
            feedforward = profile.velocity_rad_s
        return self.loops.position(dt_s, self._demand_rad, self._position_rad(),
                                   self._velocity_rad_s(), feedforward)


class NoMode(OperatingMode):
    """0x6060 holds no supported mode (a dictionary default): enabled, but no torque."""

    def torque_nm(self, dt_s: float) -> float:
        return 0.0

    def torque_steps(self, dt_s: float, count: int) -> list[float]:
        return [0.0] * count


class CyclicTorque(OperatingMode):
    """CST: torque = target torque 0x6071 + torque offset 0x60B2 (per-mille of 0x6076)."""

    def __init__(self, host: DriveHost) -> None:
        super().__init__(host)
        self._target = self.required_slot(TARGET_TORQUE)
        self._offset = self.slot(TORQUE_OFFSET)
        self._demand_nm = 0.0

    def start(self) -> None:
        self._demand_nm = 0.0
        self.status_bits = Statusword.DRIVE_FOLLOWS

    def begin_cycle(self, dt_s: float) -> None:
        permille = self.store.integer_at(self._target) + self.read(self._offset)
        self._demand_nm = self.host.units.permille_to_nm(permille)

    def torque_nm(self, dt_s: float) -> float:
        return self.loops.torque(dt_s, self._demand_nm)

    def torque_steps(self, dt_s: float, count: int) -> list[float]:
        return self.loops.torque_steps(dt_s, self._demand_nm, count)


class CyclicVelocity(OperatingMode):
    """CSV: velocity loop on target velocity 0x60FF + offset 0x60B1, torque offset 0x60B2."""

    def __init__(self, host: DriveHost) -> None:
        super().__init__(host)
        self._target = self.required_slot(TARGET_VELOCITY)
        self._offset = self.slot(VELOCITY_OFFSET)
        self._torque_offset = self.slot(TORQUE_OFFSET)
        self._demand_rad_s = 0.0
        self._feedforward_nm = 0.0

    def start(self) -> None:
        self._demand_rad_s = self._velocity_rad_s()
        self._feedforward_nm = 0.0
        self.status_bits = Statusword.DRIVE_FOLLOWS

    def begin_cycle(self, dt_s: float) -> None:
        units = self.host.units
        self._demand_rad_s = units.rpm_to_rad_s(self.store.integer_at(self._target)
                                                + self.read(self._offset))
        self._feedforward_nm = units.permille_to_nm(self.read(self._torque_offset))

    def torque_nm(self, dt_s: float) -> float:
        return self.loops.velocity(dt_s, self._demand_rad_s, self._velocity_rad_s(),
                                   self._feedforward_nm)


class CyclicPosition(OperatingMode):
    """CSP: target position 0x607A, interpolated linearly over the cycle with the matching
    velocity feed-forward (+ 0x60B1), torque offset 0x60B2; following error; the drive's
    software limits decide what becomes of a target beyond them."""

    def __init__(self, host: DriveHost) -> None:
        super().__init__(host)
        self._target = self.required_slot(TARGET_POSITION)
        self._velocity_offset = self.slot(VELOCITY_OFFSET)
        self._torque_offset = self.slot(TORQUE_OFFSET)
        self._demand_rad = 0.0
        self._target_rad = 0.0
        self._slope_rad_s = 0.0
        self._offset_rad_s = 0.0
        self._feedforward_nm = 0.0

    def start(self) -> None:
        self._demand_rad = self._target_rad = self._position_rad()
        self._slope_rad_s = self._offset_rad_s = self._feedforward_nm = 0.0
        self.status_bits = Statusword.DRIVE_FOLLOWS

    def begin_cycle(self, dt_s: float) -> None:
        increments = self.host.accepted_target(self.store.integer_at(self._target))
        if increments is None:
            return
        units = self.host.units
        target = units.increments_to_rad(increments)
        self._demand_rad = self._target_rad
        self._slope_rad_s = (target - self._target_rad) / dt_s
        self._target_rad = target
        self._offset_rad_s = units.rpm_to_rad_s(self.read(self._velocity_offset))
        self._feedforward_nm = units.permille_to_nm(self.read(self._torque_offset))

    def torque_nm(self, dt_s: float) -> float:
        slope = self._slope_rad_s
        self._demand_rad += slope * dt_s
        return self.loops.position(dt_s, self._demand_rad, self._position_rad(),
                                   self._velocity_rad_s(), slope + self._offset_rad_s,
                                   self._feedforward_nm)

    def end_cycle(self) -> None:
        self._demand_rad = self._target_rad
        self.check_following_error(self._target_rad - self._position_rad())


class ProfileVelocity(OperatingMode):
    """PVM: ramp to target velocity 0x60FF with 0x6083 / 0x6084; halt (bit 8) ramps to 0."""

    def __init__(self, host: DriveHost) -> None:
        super().__init__(host)
        self._target = self.required_slot(TARGET_VELOCITY)
        self._ramp = VelocityRamp(0.0, 0.0, 1.0, 1.0)
        self._halted = False

    def start(self) -> None:
        v = self._velocity_rad_s()
        self._ramp = VelocityRamp(v, v, 1.0, 1.0)
        self._halted = False

    def controlword(self, controlword: int, previous: int) -> None:
        self._halted = bool(controlword & Controlword.HALT)

    def begin_cycle(self, dt_s: float) -> None:
        units, ramp, store = self.host.units, self._ramp, self.store
        ramp.target_rad_s = 0.0 if self._halted else \
            units.rpm_to_rad_s(store.integer_at(self._target))
        ramp.accel_rad_s2 = units.rpm_s_to_rad_s2(store.integer(PROFILE_ACCELERATION))
        ramp.decel_rad_s2 = units.rpm_s_to_rad_s2(store.integer(PROFILE_DECELERATION))

    def torque_nm(self, dt_s: float) -> float:
        return self.loops.velocity(dt_s, self._ramp.advance(dt_s), self._velocity_rad_s())

    def end_cycle(self) -> None:
        self.status_bits = Statusword.TARGET_REACHED if self._ramp.done else 0


class ProfilePosition(ProfileFollower):
    """PPM: trapezoidal moves to 0x607A (0x6081 limited by 0x607F, 0x6083, 0x6084).

    New set-point on the 0 -> 1 edge of bit 4 (acknowledged in statusword bit 12 until bit 4
    drops), bit 5 change immediately (else one set-point is buffered), bit 6 relative to the
    last target, bit 8 halt (brake with 0x6084, resume on release). Bit 10 target reached:
    the move is done and the position within the window 0x6067. The drive's software limits
    decide what becomes of a target beyond them.
    """

    def __init__(self, host: DriveHost) -> None:
        super().__init__(host)
        self._target = self.required_slot(TARGET_POSITION)
        self._window = self.slot(POSITION_WINDOW)
        self._pending_rad: float | None = None
        self._target_increments = 0
        self._target_rad = 0.0
        self._acknowledged = False
        self._halted = False

    def start(self) -> None:
        self._demand_rad = self._target_rad = self._position_rad()
        self._target_increments = self.host.units.rad_to_increments(self._target_rad)
        self._profile, self._pending_rad = None, None
        self._acknowledged = self._halted = False
        self.status_bits = Statusword.TARGET_REACHED

    def _move_to(self, target_rad: float) -> None:
        store, units = self.store, self.host.units
        speed_rpm = store.integer(PROFILE_VELOCITY)
        if store.has(MAX_PROFILE_VELOCITY):
            speed_rpm = min(speed_rpm, store.integer(MAX_PROFILE_VELOCITY))
        previous = self._profile
        velocity = previous.velocity_rad_s if previous is not None and not previous.done else 0.0
        self._profile = TrapezoidProfile(
            self._demand_rad, velocity, target_rad, units.rpm_to_rad_s(speed_rpm),
            units.rpm_s_to_rad_s2(store.integer(PROFILE_ACCELERATION)),
            units.rpm_s_to_rad_s2(store.integer(PROFILE_DECELERATION)))

    def _halt(self) -> None:
        profile = self._profile
        if profile is None or profile.done:
            return
        v = profile.velocity_rad_s
        decel = self.host.units.rpm_s_to_rad_s2(self.store.integer(PROFILE_DECELERATION))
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
        increments = self.store.integer_at(self._target)
        if controlword & Controlword.RELATIVE:
            increments += self._target_increments
        accepted = self.host.accepted_target(increments)
        if accepted is None:
            return
        increments = accepted
        target_rad = self.host.units.increments_to_rad(increments)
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
        self.check_following_error(self._demand_rad - self._position_rad())
        self._update_bits()

    def _update_bits(self) -> None:
        profile = self._profile
        idle = (profile is None or profile.done) and self._pending_rad is None
        window = self.read(self._window) if self._window is not None else _WINDOW_DISABLED
        aim = self._demand_rad if self._halted else self._target_rad
        settled = window == _WINDOW_DISABLED or abs(aim - self._position_rad()) \
            <= self.host.units.increments_to_rad(window)
        self.status_bits = ((Statusword.TARGET_REACHED if idle and settled else 0)
                            | (Statusword.SETPOINT_ACKNOWLEDGE if self._acknowledged else 0))
