"""Waiting on a CiA 402 drive's statusword: for a state (by SDO) or for bits (motion, homing).

A state change is acknowledged within an SDO round trip or two, so states are read by SDO on
the wall clock. Motion takes plant time: with a `Step` (one communication cycle of the
caller's clock) the statusword comes from each cycle's TPDO and the timeout counts cycle
periods, so lock-step time passes while waiting; without one it is read by SDO.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from typing import Protocol

from drivers.errors import BusTimeout, HomingError
from protocols.cia402 import State, state_from_statusword

Step = Callable[[], object]
"""One communication cycle of the caller's clock (SYNC, TPDOs, RPDOs): how waits on motion
let time pass in lock-step."""

_FAULT_STATES = (State.FAULT, State.FAULT_REACTION_ACTIVE)


class StatusSource(Protocol):
    """What a wait needs of a drive: its last statusword, an SDO read of it, its fault check."""

    @property
    def node_id(self) -> int:
        """CANopen node-ID, for the messages."""
        ...

    @property
    def statusword(self) -> int:
        """The last statusword received (TPDO or SDO)."""
        ...

    def read_statusword(self) -> int:
        """Read the statusword by SDO."""
        ...

    def check(self) -> None:
        """Raise the drive's pending fault."""
        ...


def wait_state(drive: StatusSource, states: tuple[State, ...], timeout_s: float,
               fault_is_error: bool = True) -> State:
    """Read the statusword by SDO until the drive is in one of `states` (`timeout_s` in s of
    wall clock); a fault on the way raises DeviceFaultError unless `fault_is_error` is False."""
    deadline = time.monotonic() + timeout_s
    while True:
        state = state_from_statusword(drive.read_statusword())
        if state in states:
            return state
        if fault_is_error and state in _FAULT_STATES:
            drive.check()
        if time.monotonic() > deadline:
            raise BusTimeout(f"node {drive.node_id} to reach "
                             f"{' or '.join(s.value for s in states)} (now {state.value})",
                             timeout_s)


def wait_status(drive: StatusSource, done: Callable[[int], bool], what: str, timeout_s: float,
                step: Step | None, cycle_period_s: float, error_bits: int = 0) -> None:
    """Wait until `done(statusword)`; the drive's fault or any of `error_bits` (a homing
    error) raises on the way, BusTimeout naming `what` after `timeout_s` (s)."""
    for _ in status_updates(drive, timeout_s, step, cycle_period_s):
        drive.check()
        statusword = drive.statusword
        if statusword & error_bits:
            raise HomingError(drive.node_id, statusword)
        if done(statusword):
            return
    raise BusTimeout(f"node {drive.node_id}: {what} (statusword 0x{drive.statusword:04X})",
                     timeout_s)


def all_bits(bits: int) -> Callable[[int], bool]:
    """A `done` for `wait_status`: every one of `bits` set."""
    return lambda statusword: statusword & bits == bits


def status_updates(drive: StatusSource, timeout_s: float, step: Step | None,
                   cycle_period_s: float) -> Iterator[None]:
    """Yield after each statusword update for `timeout_s` (s): with `step`, one per cycle of
    `cycle_period_s` (s) from the TPDO; without, reading it by SDO on the wall clock."""
    if step is None:
        deadline = time.monotonic() + timeout_s
        while True:
            drive.read_statusword()
            yield
            if time.monotonic() > deadline:
                return
    for _ in range(math.ceil(timeout_s / cycle_period_s)):
        step()
        yield
