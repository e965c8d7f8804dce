"""The bench's cycle clocks: who sends SYNC, when, and what a cycle waits for.

LockstepClock (simulated plants): SYNC, wait for every expected TPDO of the cycle, advance the
bench time by exactly one period. Nothing depends on the machine's speed, so the same config
and seed give the same run. RealtimeClock (hardware, `--realtime`): SYNC on the wall clock at
the period, sleeping and then spinning the last `spin_s`; TPDOs that miss the next deadline
count as late frames. Both keep CycleStats, recorded in every run.
"""

from __future__ import annotations

import os
import time
from array import array
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from drivers.errors import BusTimeout
from drivers.interfaces import Driver
from drivers.network import MasterNetwork

LOCKSTEP_TIMEOUT_S = 1.0
"""Longest wall time a lock-step cycle waits for its TPDOs before the run aborts (s)."""
SPIN_S = 0.3e-3
"""Final stretch before a real-time deadline spent spinning instead of sleeping (s)."""
REALTIME_PRIORITY = 50
"""SCHED_FIFO priority a real-time run asks for (Linux, root or CAP_SYS_NICE)."""


def raise_priority(priority: int = REALTIME_PRIORITY) -> tuple[int, int] | None:
    """Run this process under SCHED_FIFO at `priority` where the OS allows it, as real-time
    test benches do, so other processes cannot delay a SYNC by a time slice. Returns the
    previous (policy, priority) to restore, or None when the scheduler could not be changed
    (not Linux, or neither root nor CAP_SYS_NICE)."""
    try:
        previous = (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority)
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (AttributeError, OSError):
        return None
    return previous


def restore_priority(previous: tuple[int, int] | None) -> None:
    """Undo `raise_priority` (its return value); nothing to do for None."""
    if previous is not None:
        os.sched_setscheduler(0, previous[0], os.sched_param(previous[1]))


def expected_tpdos(nodes: Sequence[Driver]) -> int:
    """TPDOs the nodes send after each SYNC."""
    return sum(len(node.expected_tpdo_cob_ids) for node in nodes)


@dataclass(frozen=True)
class CycleStats:
    """Cycle statistics of a run. Jitter is |SYNC-to-SYNC interval - period| (us, real time).

    An overrun is a SYNC that left more than half a period after its deadline; late frames are
    expected TPDOs that had not arrived by the next deadline. Lock-step has neither, nor jitter.
    """

    clock: str
    period_s: float
    count: int
    overruns: int
    late_frames: int
    jitter_p50_us: float | None
    jitter_p99_us: float | None
    jitter_max_us: float | None
    wall_s: float
    sim_s_per_wall_s: float | None
    scheduler: str = "default"
    """The bench process's CPU scheduling during the run ("SCHED_FIFO 50" when a real-time
    run could raise its priority, else "default")."""


class LockstepClock:
    """SYNC, then wait for the cycle's TPDOs; bench time is `count * period_s` (simulated s).

    Sets the network's heartbeat time base to the bench time, so a silent node is noticed
    after the same simulated time however fast the machine is.
    """

    name = "lockstep"

    def __init__(self, network: MasterNetwork, period_s: float, nodes: Sequence[Driver]
                 ) -> None:
        self.network = network
        self.period_s = period_s
        self.nodes = tuple(nodes)
        self.expected_tpdos = expected_tpdos(nodes)
        self.count = 0
        self._started: float | None = None
        network.now_s = lambda: self.time_s

    @property
    def time_s(self) -> float:
        """Bench time (s) at the last SYNC."""
        return self.count * self.period_s

    def cycle(self) -> None:
        """One cycle: SYNC, every expected TPDO, heartbeat check.

        Nodes whose TPDOs did not come are named in the BusTimeout and no longer waited for,
        so the cycles of a teardown still run the plant and bring the other drives to rest
        instead of timing out once per drive.
        """
        if self._started is None:
            self._started = time.perf_counter()
        self.network.send_sync()
        self.count += 1
        if not self.expected_tpdos:  # nobody left to wait for: still take in every answer
            self.network.poll(0.0)
        try:
            self.network.wait_fresh(self.expected_tpdos, LOCKSTEP_TIMEOUT_S)
        except BusTimeout:
            silent = [node for node in self.nodes if not node.fresh]
            self.nodes = tuple(node for node in self.nodes if node.fresh)
            self.expected_tpdos = expected_tpdos(self.nodes)
            names = ", ".join(str(node.node_id) for node in silent)
            raise BusTimeout(f"the TPDOs of node {names} after SYNC {self.count}",
                             LOCKSTEP_TIMEOUT_S) from None
        self.network.check_heartbeats()

    def close(self) -> None:
        """Nothing to release: lock-step changes no process state."""

    def stats(self) -> CycleStats:
        """Statistics so far (wall time from the first SYNC)."""
        wall_s = _since(self._started)
        return CycleStats(self.name, self.period_s, self.count, 0, 0, None, None, None, wall_s,
                          self.time_s / wall_s if wall_s > 0 else None)


class RealtimeClock:
    """SYNC at wall-clock deadlines `start + n * period_s`; bench time is the nominal SYNC time.

    After an overrun the schedule restarts from the late SYNC, so one slow cycle does not
    turn into a burst of back-to-back SYNCs.
    """

    name = "realtime"

    def __init__(self, network: MasterNetwork, period_s: float, nodes: Sequence[Driver],
                 spin_s: float = SPIN_S) -> None:
        self.network = network
        self.period_s = period_s
        self.expected_tpdos = expected_tpdos(nodes)
        self.spin_s = spin_s
        self.count = 0
        self.overruns = 0
        self.late_frames = 0
        self._started: float | None = None
        self._deadline = 0.0
        self._last_sync: float | None = None
        self._intervals_s = array("d")
        self.scheduler = "default"
        self._previous_priority: tuple[int, int] | None = None

    @property
    def time_s(self) -> float:
        """Bench time (s): the nominal time of the last SYNC."""
        return self.count * self.period_s

    def _sleep_until(self, deadline: float) -> float:
        """Sleep, then spin, until `deadline` (perf_counter s); returns the time reached."""
        remaining = deadline - time.perf_counter() - self.spin_s
        if remaining > 0:
            time.sleep(remaining)
        now = time.perf_counter()
        while now < deadline:
            now = time.perf_counter()
        return now

    def cycle(self) -> None:
        """One cycle: SYNC at its deadline, then the TPDOs until the next deadline."""
        if self._started is None:
            self._previous_priority = raise_priority()
            if self._previous_priority is not None:
                self.scheduler = f"SCHED_FIFO {REALTIME_PRIORITY}"
            self._started = self._deadline = time.perf_counter()
        now = self._sleep_until(self._deadline)
        if now - self._deadline > 0.5 * self.period_s:
            self.overruns += 1
            self._deadline = now
        self.network.send_sync()
        if self._last_sync is not None:
            self._intervals_s.append(now - self._last_sync)
        self._last_sync = now
        self.count += 1
        self._deadline += self.period_s
        try:
            self.network.wait_fresh(self.expected_tpdos,
                                    max(0.0, self._deadline - time.perf_counter()))
        except BusTimeout:
            self.late_frames += self.expected_tpdos - self.network.fresh_count
        self.network.check_heartbeats()

    def close(self) -> None:
        """Give the process its scheduling back (the run's cycles are over)."""
        restore_priority(self._previous_priority)
        self._previous_priority = None

    def stats(self) -> CycleStats:
        """Statistics so far, jitter percentiles over every SYNC interval."""
        wall_s = _since(self._started)
        jitter_us = np.abs(np.frombuffer(self._intervals_s, dtype=np.float64)
                           - self.period_s) * 1e6
        p50, p99, peak = ((float(np.percentile(jitter_us, 50)),
                           float(np.percentile(jitter_us, 99)), float(jitter_us.max()))
                          if jitter_us.size else (None, None, None))
        return CycleStats(self.name, self.period_s, self.count, self.overruns,
                          self.late_frames, p50, p99, peak, wall_s,
                          self.time_s / wall_s if wall_s > 0 else None, self.scheduler)


Clock = LockstepClock | RealtimeClock


def _since(started: float | None) -> float:
    """Wall time (s) since the first SYNC at perf_counter `started`, 0 before it."""
    return 0.0 if started is None else time.perf_counter() - started
