"""HMM (homing mode 6) of a simulated CiA 402 drive.

CiA 402 methods 37 and 35 take the current position as home: the position there becomes the
home offset 0x607C (0 without it). Methods 19-22 home on the edge of a home switch (without
index pulse) when the drive has one wired (DriveHost.home_switch): 19 and 20 on a positive
switch (active above its edge), 21 and 22 on a negative one (active below it); 19 and 22 end
moving negative, 20 and 21 moving positive. From the side the final approach starts on, the
drive moves at the zero-search speed 0x6099:02 until the switch changes state; from the
other side it first moves the other way at the switch-search speed 0x6099:01 until the switch
changes, then approaches; ramps with 0x609A. Home is where the switch changed, its position
the home offset. A switch method without a switch is a homing error (statusword bit 13).
Bit 4 starts homing on its rising edge; dropping it or setting halt (bit 8) interrupts a
homing in progress. Statusword bits 12 (homing attained) and 10 (target reached) as CiA 402
codes them. Methods that search limit switches and index pulses need sensors the plants do
not model; a vendor's searching methods plug in through `search` (sim.epos.homing).
"""

from __future__ import annotations

import enum
from typing import ClassVar

from protocols.cia402 import Controlword, Statusword
from protocols.objects import HOME_OFFSET, HOMING_ACCELERATION, HOMING_METHOD, HOMING_SPEEDS
from sim.cia402.drive_host import DriveHost
from sim.cia402.modes import ProfileFollower
from sim.cia402.profiles import VelocityRamp

HOME_ON_CURRENT_POSITION = frozenset({35, 37})
"""CiA 402 homing methods whose home is where the motor stands."""
HOME_SWITCH_METHODS = {19: (True, -1.0), 20: (True, 1.0), 21: (False, 1.0), 22: (False, -1.0)}
"""Home-switch methods -> (positive switch: active above its edge, final direction)."""


class _Phase(enum.Enum):
    IDLE = "not started or interrupted"
    SEARCHING = "a method is searching for home"
    ATTAINED = "homing attained"
    ERROR = "homing error"


class SwitchSearch:
    """The motion of a home-switch method (module docstring), one substep at a time."""

    def __init__(self, host: DriveHost, method: int, switch_active: bool) -> None:
        positive, final = HOME_SWITCH_METHODS[method]
        self.host = host
        self.loops = host.loops
        self.final = final
        self.approach_from = positive == (final < 0)
        """The switch state on the side the final approach starts from."""
        store, units = host.store, host.units
        self.zero_speed_rad_s = units.rpm_to_rad_s(store.integer(HOMING_SPEEDS, 2))
        accel = units.rpm_s_to_rad_s2(store.integer(HOMING_ACCELERATION))
        self.approaching = switch_active == self.approach_from
        speed = (final * self.zero_speed_rad_s if self.approaching
                 else -final * units.rpm_to_rad_s(store.integer(HOMING_SPEEDS, 1)))
        self.ramp = VelocityRamp(host.velocity_rad_s(), speed, accel, accel)
        self.found = False

    def torque_nm(self, dt_s: float) -> float:
        """The velocity loop on the search's ramp; the switch looked at every substep."""
        active = self.host.home_switch()
        if self.approaching and active != self.approach_from:
            self.found = True
        elif not self.approaching and active == self.approach_from:
            self.approaching = True
            self.ramp.target_rad_s = self.final * self.zero_speed_rad_s
        return self.loops.velocity(dt_s, self.ramp.advance(dt_s), self.host.velocity_rad_s())


class Homing(ProfileFollower):
    """Homing on the current position (see the module docstring).

    A subclass adds methods that move: it extends METHODS, starts its motion in `search`,
    supplies the torque law while `searching` and calls `home_found` at home.
    """

    METHODS: ClassVar[frozenset[int]] = HOME_ON_CURRENT_POSITION | frozenset(HOME_SWITCH_METHODS)
    """Values of 0x6098 this homing accepts."""

    def __init__(self, host: DriveHost) -> None:
        super().__init__(host)
        self._phase = _Phase.IDLE
        self.switch_search: SwitchSearch | None = None
        """The motion of a home-switch method in progress."""

    @property
    def searching(self) -> bool:
        """True while a searching method is on its way home."""
        return self._phase is _Phase.SEARCHING

    def start(self) -> None:
        self.hold(self._position_rad())
        if self._phase is not _Phase.ATTAINED:
            self._phase = _Phase.IDLE
        self._update_bits()

    def controlword(self, controlword: int, previous: int) -> None:
        start = Controlword.HOMING_START
        if controlword & ~previous & start and not controlword & Controlword.HALT:
            self._begin(self.store.integer(HOMING_METHOD))
        elif self._phase is _Phase.SEARCHING and (
                not controlword & start or controlword & Controlword.HALT):
            self._phase = _Phase.IDLE
            self.switch_search = None
            self.hold(self._position_rad())
        self._update_bits()

    def _begin(self, method: int) -> None:
        self.hold(self._position_rad())
        self.switch_search = None
        if method in HOME_SWITCH_METHODS:
            active = self.host.home_switch()
            if active is None:  # no switch wired to the drive
                self._phase = _Phase.ERROR
                return
            self.switch_search = SwitchSearch(self.host, method, active)
            self._phase = _Phase.SEARCHING
        elif method in HOME_ON_CURRENT_POSITION or not self.search(method):
            self.home_found()
        else:
            self._phase = _Phase.SEARCHING

    def search(self, method: int) -> bool:
        """Start the motion of searching method `method`; False when it has none (home is
        here). The base has no searching method."""
        return False

    def home_position_increments(self) -> int:
        """Position (increments) the drive reads at home: the home offset 0x607C."""
        store = self.store
        return store.integer(HOME_OFFSET) if store.has(HOME_OFFSET) else 0

    def home_found(self) -> None:
        """Home is where the motor stands: redefine the position there and hold it."""
        host = self.host
        shift = host.set_position(host.units.increments_to_rad(self.home_position_increments()))
        self.hold(self.demand_rad - shift)
        self._phase = _Phase.ATTAINED

    def torque_nm(self, dt_s: float) -> float:
        search = self.switch_search
        if search is None:
            return self.follow_profile(dt_s)
        torque = search.torque_nm(dt_s)
        if search.found:  # home is here: the position there becomes the home offset
            self.switch_search = None
            self.host.set_position(
                self.host.units.increments_to_rad(self.home_position_increments()))
            self.hold(self._position_rad())
            self._phase = _Phase.ATTAINED
        return torque

    def end_cycle(self) -> None:
        self._update_bits()

    def _update_bits(self) -> None:
        phase = self._phase
        if phase is _Phase.ATTAINED:
            self.status_bits = Statusword.HOMING_ATTAINED | Statusword.TARGET_REACHED
        elif phase is _Phase.IDLE:
            self.status_bits = Statusword.TARGET_REACHED
        elif phase is _Phase.ERROR:
            self.status_bits = Statusword.HOMING_ERROR
        else:
            self.status_bits = 0
