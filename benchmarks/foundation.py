"""Foundation benchmarks: lock-step cycle cost, SDO round trip, real-time jitter.

Measured in one run, so the ratios compare figures taken on the same machine at the same time:
  floor        the raw python-can `virtual` cost of the lock-step's 10 frames per cycle (one
               thread: send SYNC, receive it, send 6 TPDOs, receive them, send 3 RPDOs,
               receive them), with StiffBench's frame sizes;
  stiffbench   the 3-drive lock-step bench of benchmarks/lockstep_bench.py (simulated EPOS4
               drives, master drivers, lock-step clock, PD law), no recording;
  +trace       the same with every frame written to an ASC trace, as `bench run` does;
  SDO          expedited and segmented uploads from a simulated drive, StiffBench's client
               (one thread) against the `canopen` package's client (its notifier thread) on the
               same simulated drive served in a thread;
  real time    the 3-drive bench on the wall clock at 1 kHz: SYNC period jitter and overruns.

    python benchmarks/foundation.py [--repeats 3] [--seconds 5] [--realtime-seconds 10]

Variants rotate order between repeats; min/median/max are printed since the machine is shared.
"""

from __future__ import annotations

import argparse
import itertools
import os
import statistics
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path

import can
import canopen

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.clock import RealtimeClock
from bench.trace import TraceWriter
from benchmarks.lockstep_bench import CYCLE_PERIOD_S, NODE_IDS, StiffbenchLockstep
from protocols.od import EPOS4_EDS_PATH

_channels = itertools.count(1)

TPDO_SIZES = ((0x180, 8), (0x280, 4))
RPDO_SIZES = ((0x200, 8),)


def fresh_channel() -> str:
    """A virtual channel no other variant uses."""
    return f"foundation-bench-{os.getpid()}-{next(_channels)}"


class Floor:
    """The transport floor: the same frames on two python-can virtual buses, one thread."""

    def __init__(self, channel: str) -> None:
        self.master = can.Bus(interface="virtual", channel=channel)
        self.slave = can.Bus(interface="virtual", channel=channel)

        def frame(cob_id: int, size: int) -> can.Message:
            return can.Message(arbitration_id=cob_id, data=bytes(size), is_extended_id=False)

        self.sync = frame(0x80, 0)
        self.tpdos = [frame(base + n, size) for n in NODE_IDS for base, size in TPDO_SIZES]
        self.rpdos = [frame(base + n, size) for n in NODE_IDS for base, size in RPDO_SIZES]

    def cycle(self) -> None:
        """SYNC, 6 TPDOs, 3 RPDOs, each sent and received."""
        master, slave = self.master, self.slave
        master.send(self.sync)
        slave.recv(1.0)
        for msg in self.tpdos:
            slave.send(msg)
        for _ in self.tpdos:
            master.recv(1.0)
        for msg in self.rpdos:
            master.send(msg)
        for _ in self.rpdos:
            slave.recv(1.0)

    def close(self) -> None:
        """Shut both buses down."""
        self.master.shutdown()
        self.slave.shutdown()


class TracedLockstep(StiffbenchLockstep):
    """The lock-step bench with an ASC trace of every frame, as a run writes it."""

    def __init__(self, channel: str) -> None:
        self._folder = tempfile.TemporaryDirectory()
        self._trace = TraceWriter(Path(self._folder.name) / "trace.asc")
        super().__init__(channel)
        self.network.on_frame = self._trace.on_frame
        self.network.on_data_frame = self._trace.on_data_frame

    def close(self) -> None:
        """Close the bench, then the trace."""
        super().close()
        self._trace.close()
        self._folder.cleanup()


def time_cycles(cycle: Callable[[], None], warmup_s: float, seconds: float) -> float:
    """Mean wall time of one cycle (us) over `seconds` after `warmup_s` untimed."""
    end = time.perf_counter() + warmup_s
    while time.perf_counter() < end:
        cycle()
    n, start = 0, time.perf_counter()
    end = start + seconds
    while True:
        for _ in range(100):
            cycle()
        n += 100
        now = time.perf_counter()
        if now >= end:
            return (now - start) / n * 1e6


def spread(values: list[float]) -> str:
    """median [min..max]."""
    return (f"{statistics.median(values):,.1f} [{min(values):,.1f}..{max(values):,.1f}]")


def lockstep_figures(repeats: int, warmup_s: float, seconds: float) -> None:
    """Cycle cost of floor, stiffbench and stiffbench+trace, with their ratios."""
    variants: dict[str, Callable[[str], object]] = {
        "floor": Floor, "stiffbench": StiffbenchLockstep, "+trace": TracedLockstep}
    costs: dict[str, list[float]] = {name: [] for name in variants}
    names = list(variants)
    for r in range(repeats):
        for name in names[r % len(names):] + names[:r % len(names)]:
            bench = variants[name](fresh_channel())
            try:
                costs[name].append(time_cycles(bench.cycle, warmup_s, seconds))
            finally:
                bench.close()
            print(f"  repeat {r + 1}/{repeats} {name:<11} {costs[name][-1]:8.1f} us/cycle",
                  flush=True)
    print(f"\nlock-step, {len(NODE_IDS)} drives at {1 / CYCLE_PERIOD_S:.0f} Hz, "
          f"median [min..max] of {repeats}")
    for name in names:
        cps = [1e6 / c for c in costs[name]]
        print(f"  {name:<11} {spread(costs[name])} us/cycle   {spread(cps)} cycles/s   "
              f"{spread([c * CYCLE_PERIOD_S for c in cps])} sim s/wall s")
    for name in ("stiffbench", "+trace"):
        ratios = [a / b for a, b in zip(costs[name], costs["floor"], strict=True)]
        print(f"  {name}/floor cost ratio {spread(ratios)} (goal <= 3)")


def sdo_figures(count: int) -> None:
    """SDO round trips (us) with StiffBench's client and with canopen's, same simulated drive."""
    bench = StiffbenchLockstep(fresh_channel())
    try:
        client = bench.drives[0].sdo  # one SDO client per node: it owns COB-ID 0x581
        ours = {}
        for label, index in (("expedited 0x6041", 0x6041), ("segmented 0x1008", 0x1008)):
            samples = []
            for _ in range(count):
                t0 = time.perf_counter()
                client.upload(index, 0)
                samples.append((time.perf_counter() - t0) * 1e6)
            ours[label] = statistics.median(samples)
    finally:
        bench.close()
    theirs = canopen_sdo_round_trips(count)
    print("\nSDO round trip (median us)")
    for label, value in ours.items():
        print(f"  {label:<17} stiffbench {value:8.1f}   canopen {theirs[label]:8.1f}   "
              f"ratio {value / theirs[label]:.2f}")


def canopen_sdo_round_trips(count: int) -> dict[str, float]:
    """The same uploads by canopen's SdoClient, our simulated drive served in a thread."""
    channel = fresh_channel()
    bench = StiffbenchLockstep(channel)
    bench.network.idle = None
    stop = threading.Event()
    server = threading.Thread(target=bench.sim.serve, args=(stop,), daemon=True)
    server.start()
    network = canopen.Network()
    network.connect(interface="virtual", channel=channel)
    try:
        node = network.add_node(1, str(EPOS4_EDS_PATH))
        out = {}
        for label, index in (("expedited 0x6041", 0x6041), ("segmented 0x1008", 0x1008)):
            samples = []
            for _ in range(count):
                t0 = time.perf_counter()
                node.sdo.upload(index, 0)
                samples.append((time.perf_counter() - t0) * 1e6)
            out[label] = statistics.median(samples)
        return out
    finally:
        network.disconnect()
        stop.set()
        server.join(2.0)
        bench.master_bus.shutdown()
        bench.sim_bus.shutdown()


def realtime_figures(seconds: float) -> None:
    """The 3-drive bench on the wall clock at 1 kHz for `seconds`: jitter and overruns."""
    bench = StiffbenchLockstep(fresh_channel())
    try:
        bench.clock = RealtimeClock(bench.network, CYCLE_PERIOD_S, bench.drives)
        for _ in range(round(seconds / CYCLE_PERIOD_S)):
            bench.cycle()
        bench.clock.close()
        stats = bench.clock.stats()
    finally:
        bench.close()
    print(f"\nreal time, {len(NODE_IDS)} drives at {1 / CYCLE_PERIOD_S:.0f} Hz for {seconds:g} s: "
          f"{stats.count} cycles, SYNC period jitter p50 {stats.jitter_p50_us:.1f} us, "
          f"p99 {stats.jitter_p99_us:.1f} us, max {stats.jitter_max_us:.1f} us, "
          f"{stats.overruns} overruns, {stats.late_frames} late frames, "
          f"scheduler {stats.scheduler}")


def main(argv: list[str] | None = None) -> int:
    """Print every figure; exit 0."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--warmup", type=float, default=1.0, help="untimed s per variant")
    parser.add_argument("--seconds", type=float, default=5.0, help="timed s per variant")
    parser.add_argument("--sdo-count", type=int, default=2000, help="round trips per kind")
    parser.add_argument("--realtime-seconds", type=float, default=10.0)
    args = parser.parse_args(argv)
    print(f"foundation benchmarks: Python {sys.version.split()[0]}, python-can {can.__version__}, "
          f"canopen {canopen.__version__}, {os.cpu_count()} CPUs", flush=True)
    lockstep_figures(args.repeats, args.warmup, args.seconds)
    sdo_figures(args.sdo_count)
    realtime_figures(args.realtime_seconds)
    return 0


if __name__ == "__main__":
    sys.exit(main())
