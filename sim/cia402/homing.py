"""HMM (homing mode 6) of a simulated CiA 402 drive.

CiA 402 methods 37 and 35 take the current position as home: the position there becomes the
home offset 0x607C (0 without it). Bit 4 starts homing on its rising edge; dropping it or
setting halt (bit 8) interrupts a homing in progress. Statusword bits 12 (homing attained)
and 10 (target reached) as CiA 402 codes them. The standard methods that search limit or
home switches and index pulses need sensors the plants do not model; a vendor's searching
methods plug in through `search` (sim.epos.homing).
"""

from __future__ import annotations

import enum
from typing import ClassVar

from protocols.cia402 import Controlword, Statusword
from protocols.objects import HOME_OFFSET, HOMING_METHOD
from sim.cia402.drive_host import DriveHost
from sim.cia402.modes import ProfileFollower

HOME_ON_CURRENT_POSITION = frozenset({35, 37})
"""CiA 402 homing methods whose home is where the motor stands."""


class _Phase(enum.Enum):
    IDLE = "not started or interrupted"
    SEARCHING = "a method is searching for home"
    ATTAINED = "homing attained"


class Homing(ProfileFollower):
    """Homing on the current position (see the module docstring).

    A subclass adds methods that move: it extends METHODS, starts its motion in `search`,
    supplies the torque law while `searching` and calls `home_found` at home.
    """

    METHODS: ClassVar[frozenset[int]] = HOME_ON_CURRENT_POSITION
    """Values of 0x6098 this homing accepts."""

    def __init__(self, host: DriveHost) -> None:
        super().__init__(host)
        self._phase = _Phase.IDLE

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
            self.hold(self._position_rad())
        self._update_bits()

    def _begin(self, method: int) -> None:
        self.hold(self._position_rad())
        if method in HOME_ON_CURRENT_POSITION or not self.search(method):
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
        return self.follow_profile(dt_s)

    def end_cycle(self) -> None:
        self._update_bits()

    def _update_bits(self) -> None:
        phase = self._phase
        if phase is _Phase.ATTAINED:
            self.status_bits = Statusword.HOMING_ATTAINED | Statusword.TARGET_REACHED
        elif phase is _Phase.IDLE:
            self.status_bits = Statusword.TARGET_REACHED
        else:
            self.status_bits = 0
