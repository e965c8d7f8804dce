"""Bringing every drive to rest and disabling it, together, whatever happened (teardown).

A teardown must not let one drive coast because another one failed: every enabled drive is
quick-stopped first (each on its own quick-stop ramp), then the cycles run until every one of
them stands still, then all are disabled. A cycle that raises (a lost node, a fault on another
drive) is logged and the cycles go on, so the healthy drives keep ramping down; a drive that
cannot be reached by SDO is stopped by NMT, which makes it perform its abort-connection
reaction (0x6007), and a lost node stops by its own heartbeat consumer.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Iterable
from typing import Protocol

from drivers.drive_waits import Step

log = logging.getLogger(__name__)


class Stoppable(Protocol):
    """What stopping needs of a drive (drivers.cia402.Cia402Drive, and a slider's drive)."""

    @property
    def node_id(self) -> int:
        """CANopen node-ID, for the log."""
        ...

    @property
    def halt_timeout_s(self) -> float:
        """Longest wait for the drive to come to rest on its quick-stop ramp (s)."""
        ...

    @property
    def cycle_period_s(self) -> float:
        """The communication cycle period the drive runs on (s)."""
        ...

    @property
    def silent(self) -> bool:
        """The node's TPDOs stopped coming (it is stopped last: it answers nothing)."""
        ...

    @property
    def at_rest(self) -> bool:
        """True once the drive's last statusword shows it at rest after the quick stop."""
        ...

    def read_statusword(self) -> int:
        """Read the statusword by SDO."""
        ...

    def begin_safe_stop(self) -> bool:
        """Zero set-points and quick stop if enabled; True while it ramps down. Never
        raises."""
        ...

    def finish_safe_stop(self) -> None:
        """Disable voltage; never raises."""
        ...


def stop_drives(drives: Iterable[Stoppable], step: Step | None = None) -> None:
    """Quick-stop every enabled drive at once, cycle `step` until all of them stand still (at
    most the longest of their halt timeouts), then disable every drive. Never raises.

    Without `step` (no clock) the drives are disabled once each has been given its halt time
    on the wall clock by SDO reads (see `wait_at_rest`).
    """
    drives = tuple(sorted(drives, key=lambda drive: drive.silent))
    ramping = [drive for drive in drives if drive.begin_safe_stop()]
    if ramping:
        if step is None:
            for drive in ramping:
                wait_at_rest(drive)
        else:
            _cycle_until_at_rest(ramping, step)
    for drive in drives:
        drive.finish_safe_stop()


def _cycle_until_at_rest(ramping: list[Stoppable], step: Step) -> None:
    """Run cycles until every ramping drive is at rest; a failing cycle is logged once per
    message and does not end the wait."""
    cycles = max(math.ceil(drive.halt_timeout_s / drive.cycle_period_s) for drive in ramping)
    seen: set[str] = set()
    for _ in range(cycles):
        if all(drive.at_rest for drive in ramping):
            return
        try:
            step()
        except Exception as error:  # a teardown cycle goes on whatever failed
            if str(error) not in seen:
                seen.add(str(error))
                log.warning("teardown cycle: %s", error)
    moving = [drive.node_id for drive in ramping if not drive.at_rest]
    if moving:
        log.error("teardown: node %s not at rest after the halt timeout; disabling",
                  ", ".join(map(str, moving)))


def wait_at_rest(drive: Stoppable) -> None:
    """Without a clock: read the drive's statusword by SDO until it is at rest or its halt
    timeout has passed on the wall clock."""
    deadline = time.monotonic() + drive.halt_timeout_s
    while time.monotonic() < deadline:
        try:
            drive.read_statusword()
        except Exception as error:  # a safe stop goes on whatever failed
            log.warning("node %d: safe stop: %s", drive.node_id, error)
            return
        if drive.at_rest:
            return
