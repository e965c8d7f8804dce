"""Lock-step and real-time SYNC clocks against a minimal responder on a virtual bus."""


import gc

import can
import pytest

import bench.clock
from bench.clock import LockstepClock, RealtimeClock
from drivers.errors import BusTimeout
from drivers.network import MasterNetwork
from protocols.cobid import SYNC

TPDOS = (0x181, 0x281)


class Responder:
    """Answers each SYNC with TPDOs 0x181 and 0x281, except at the SYNCs listed in `silent`."""

    def __init__(self, bus: can.BusABC, silent: frozenset[int] = frozenset()) -> None:
        self.bus = bus
        self.silent = silent
        self.syncs = 0

    def poll(self) -> int:
        handled = 0
        while (msg := self.bus.recv(0.0)) is not None:
            handled += 1
            if msg.arbitration_id == SYNC:
                self.syncs += 1
                if self.syncs not in self.silent:
                    for cob_id in TPDOS:
                        self.bus.send(can.Message(arbitration_id=cob_id, data=bytes(8),
                                                  is_extended_id=False))
        return handled


class Node:
    """The master's view of the responder: one TPDO per COB-ID, freshness per SYNC."""

    def __init__(self, network: MasterNetwork) -> None:
        self.network = network
        self.node_id = 1
        self.expected_tpdo_cob_ids = TPDOS
        self.stamps = dict.fromkeys(TPDOS, -1)
        for cob_id in TPDOS:
            network.subscribe(cob_id, lambda _data, _t, c=cob_id: self.arrived(c))

    def arrived(self, cob_id: int) -> None:
        self.stamps[cob_id] = self.network.mark_fresh(self.stamps[cob_id])

    @property
    def fresh(self) -> bool:
        return all(stamp == self.network.sync_count for stamp in self.stamps.values())

    def check(self) -> None:
        """A responder never faults."""


def clocked(clock_type: type, master: can.BusABC, responder: Responder, period_s: float
            ) -> LockstepClock | RealtimeClock:
    network = MasterNetwork(master, idle=responder.poll)
    return clock_type(network, period_s, [Node(network)])


def test_lockstep_advances_exactly_one_period_per_cycle(bus_pair) -> None:
    master, device = bus_pair
    responder = Responder(device)
    clock = clocked(LockstepClock, master, responder, 0.002)
    for _ in range(50):
        clock.cycle()
    assert clock.count == responder.syncs == 50
    assert clock.time_s == pytest.approx(0.1)
    assert clock.network.now_s() == clock.time_s
    stats = clock.stats()
    assert (stats.clock, stats.count, stats.overruns, stats.late_frames) == ("lockstep", 50, 0, 0)
    assert stats.jitter_p99_us is None and stats.sim_s_per_wall_s > 0


def test_lockstep_missing_tpdo_times_out(bus_pair, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(bench.clock, "LOCKSTEP_TIMEOUT_S", 0.05)
    master, device = bus_pair
    clock = clocked(LockstepClock, master, Responder(device, frozenset({3})), 0.001)
    clock.cycle()
    clock.cycle()
    with pytest.raises(BusTimeout, match="the TPDOs of node 1 after SYNC 3"):
        clock.cycle()


def test_realtime_measures_jitter_and_late_frames(bus_pair) -> None:
    master, device = bus_pair
    clock = clocked(RealtimeClock, master, Responder(device, frozenset({10})), 0.001)
    for _ in range(200):
        clock.cycle()
    stats = clock.stats()
    assert stats.clock == "realtime" and stats.count == 200
    assert stats.late_frames >= 2  # the silent cycle's two; a loaded machine may add some
    assert stats.wall_s >= 0.199
    assert 0 <= stats.jitter_p50_us <= stats.jitter_p99_us <= stats.jitter_max_us


def test_realtime_freezes_the_heap_and_counts_collections_in_its_cycles(bus_pair) -> None:
    master, device = bus_pair
    clock = clocked(RealtimeClock, master, Responder(device), 0.001)
    clock.cycle()
    assert gc.get_freeze_count() > 0  # setup's objects are out of the collector's way
    for _ in range(20):
        clock.cycle()
        gc.collect(0)  # what a cycle's garbage would trigger
    clock.close()
    assert gc.get_freeze_count() == 0
    stats = clock.stats()
    assert stats.gc_collections is not None and stats.gc_collections >= 20
    assert stats.gc_pause_max_us is not None and stats.gc_pause_total_ms is not None
    assert 0 < stats.gc_pause_max_us <= stats.gc_pause_total_ms * 1e3


def test_lockstep_stops_waiting_for_a_node_that_went_silent(bus_pair, monkeypatch) -> None:
    monkeypatch.setattr(bench.clock, "LOCKSTEP_TIMEOUT_S", 0.05)
    master, device = bus_pair
    responder = Responder(device, silent=frozenset(range(3, 100)))
    clock = clocked(LockstepClock, master, responder, 0.001)
    clock.cycle()
    clock.cycle()
    with pytest.raises(BusTimeout, match="the TPDOs of node 1 after SYNC 3"):
        clock.cycle()
    for _ in range(5):  # a teardown's cycles: the plant runs on, nobody waits for node 1
        clock.cycle()
    assert clock.count == responder.syncs == 8 and clock.expected_tpdos == 0
