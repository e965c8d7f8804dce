"""SimBench: lock-step cycle, determinism, cycle period, fault injection, plant limits, serve."""

from __future__ import annotations

import struct
import threading
import time

import can
import pytest

from protocols.cia402 import Mode, State
from protocols.emcy import decode_emcy
from protocols.nmt import NmtCommand
from sim.epos.drive import VirtualEpos4
from sim.faults import FaultInjection, FaultKind
from sim.plant import PlantLimitError
from sim.plants.free_motor import FreeMotorParams, FreeMotorPlant
from sim.simbench import SimBench


def _drives_bench(make_bench, count=1, **kwargs):
    drives = [VirtualEpos4(n, n - 1) for n in range(1, count + 1)]
    raw = make_bench(drives, FreeMotorPlant([FreeMotorParams()] * count), **kwargs)
    for n in range(1, count + 1):
        raw.write(n, 0x6060, 0, Mode.CSP, 1)
        raw.write(n, 0x1017, 0, 10, 2)
    raw.nmt(NmtCommand.START)
    return raw, drives


def _run_csp_script(raw, count: int, cycles: int) -> list[tuple[int, bytes]]:
    """Enable every drive by RPDO, then a position ramp per drive; every frame the bench sent."""
    for k in range(cycles):
        for n in range(1, count + 1):
            controlword = (0x06, 0x07)[k] if k < 2 else 0x0F
            raw.exchange(0x200 + n, struct.pack("<Hh", controlword, 0))
            raw.exchange(0x300 + n, struct.pack("<i", 25 * n * max(k - 3, 0)))
        raw.sync()
    return [(m.arbitration_id, bytes(m.data)) for m in raw.frames]


def test_lock_step_is_deterministic(make_bench, channel):
    runs = []
    for _ in range(2):
        raw, drives = _drives_bench(make_bench, count=3)
        runs.append(_run_csp_script(raw, 3, 300))
        assert all(d.state is State.OPERATION_ENABLED for d in drives)
        raw.bus.shutdown()
        raw.sim.bus.shutdown()
    assert runs[0] == runs[1]
    tpdos = [f for f in runs[0] if f[0] == 0x181]
    assert len(tpdos) == 300
    assert struct.unpack("<Hi", tpdos[-1][1])[1] == pytest.approx(25 * 296, abs=30)
    heartbeats = [f for f in runs[0] if f == (0x701, b"\x05")]
    assert len(heartbeats) == 30  # 10 ms on the simulated time base, 300 ms simulated


def test_on_the_direct_bus_the_bench_sends_the_same_frames_as_on_python_cans(make_bench):
    """Tuple frames both ways (protocols.frames) change nothing the devices do or send."""
    runs = {}
    for interface in ("virtual", "direct"):
        raw, _ = _drives_bench(make_bench, count=2, interface=interface)
        runs[interface] = _run_csp_script(raw, 2, 120)
    assert len(runs["direct"]) > 2 * 120 and runs["direct"] == runs["virtual"]


def test_cycle_period_comes_from_0x1006(make_bench):
    raw, _ = _drives_bench(make_bench)
    raw.write(1, 0x1006, 0, 2500, 4)
    raw.sync(4)
    assert raw.sim.plant.time_s == pytest.approx(0.010)
    assert raw.sim.time_ns == 10_000_000
    raw.write(1, 0x1006, 0, 0, 4)  # unset: the bench default, 1 ms
    raw.sync(2)
    assert raw.sim.time_ns == 12_000_000


def test_silent_node_stops_answering(make_bench):
    raw, _ = _drives_bench(make_bench, faults=[FaultInjection(FaultKind.SILENT, 1, at_s=0.005)])
    assert {m.arbitration_id for m in raw.sync(4)} == {0x181, 0x281}
    assert raw.sync(2) == []
    assert raw.exchange(0x601, bytes((0x40, 0x00, 0x10, 0, 0, 0, 0, 0))) == []


def test_heartbeat_stop_leaves_the_pdos_running(make_bench):
    raw, _ = _drives_bench(make_bench)
    raw.sim.inject(FaultInjection("heartbeat_stop", 1, at_s=0.025))
    ids = [m.arbitration_id for _ in range(50) for m in raw.sync()]
    assert ids.count(0x701) == 2 and ids.count(0x181) == 50


def test_injected_drive_fault_sends_its_emcy(make_bench):
    fault = FaultInjection(FaultKind.DRIVE_FAULT, 1, at_s=0.003, emcy_code=0x2310)
    raw, drives = _drives_bench(make_bench, faults=[fault])
    raw.sync(5)
    emcys = [decode_emcy(bytes(m.data)) for m in raw.frames if m.arbitration_id == 0x81]
    assert [e.error_code for e in emcys] == [0x2310] and drives[0].state is State.FAULT
    assert raw.read(1, 0x603F) == 0x2310 and raw.read(1, 0x1001) == 0x03


class _Fenced(FreeMotorPlant):
    """A free motor that may not pass 1 rad."""

    def step(self, dt_s, torques_nm):
        super().step(dt_s, torques_nm)
        if self.axis_position_rad(0) > 1.0:
            raise PlantLimitError("fence hit", axis=0, emcy_code=0x8A81)


def test_plant_limit_faults_the_drive_of_its_axis(make_bench):
    drive = VirtualEpos4(1, 0)
    raw = make_bench([drive], _Fenced([FreeMotorParams()]))
    raw.nmt(NmtCommand.START)
    raw.write(1, 0x6060, 0, Mode.CSV, 1)
    raw.write(1, 0x60FF, 0, 600, 4, signed=True)
    for controlword in (0x06, 0x07, 0x0F):
        raw.write(1, 0x6040, 0, controlword, 2)
    raw.sync(200)
    assert drive.state is State.FAULT
    emcys = [decode_emcy(bytes(m.data)).error_code for m in raw.frames
             if m.arbitration_id == 0x81]
    assert emcys == [0x8A81]


def test_bench_rejects_inconsistent_devices(channel):
    bus = can.Bus(interface="virtual", channel=channel)
    try:
        plant = FreeMotorPlant([FreeMotorParams()] * 2)
        with pytest.raises(ValueError, match="share a node-ID"):
            SimBench(bus, [VirtualEpos4(1, 0), VirtualEpos4(1, 1)], plant)
        with pytest.raises(ValueError, match="same plant axis"):
            SimBench(bus, [VirtualEpos4(1, 0), VirtualEpos4(2, 0)], plant)
        with pytest.raises(ValueError, match="not on the bench"):
            SimBench(bus, [VirtualEpos4(1, 0)], plant, faults=[FaultInjection("silent", 9)])
        with pytest.raises(ValueError, match="no axis"):
            SimBench(bus, [VirtualEpos4(1, "motor7")], plant)
        with pytest.raises(ValueError, match="negative"):
            FaultInjection("silent", 1, at_s=-1.0)
        with pytest.raises(ValueError, match="'unplugged' is not a valid FaultKind"):
            FaultInjection("unplugged", 1)
    finally:
        bus.shutdown()


def test_serve_in_real_time_beats_on_the_wall_clock(channel):
    master = can.Bus(interface="virtual", channel=channel)
    sim_bus = can.Bus(interface="virtual", channel=channel)
    drive = VirtualEpos4(1, 0)
    drive.node.store.commission(0x1017, 0, 20)  # ms
    sim = SimBench(sim_bus, [drive], FreeMotorPlant([FreeMotorParams()]), realtime=True)
    stop = threading.Event()
    server = threading.Thread(target=sim.serve, args=(stop,))
    server.start()
    try:
        time.sleep(0.25)
    finally:
        stop.set()
        server.join(timeout=2.0)
        beats = []
        while (msg := master.recv(0.0)) is not None:
            beats.append(msg)
        master.shutdown()
        sim_bus.shutdown()
    assert not server.is_alive()
    assert [bytes(m.data) for m in beats[:2]] == [b"\x00", b"\x7f"]  # boot-up, heartbeat
    assert 8 <= len(beats) - 1 <= 13


class _Counted(FreeMotorPlant):
    """A free motor that counts the whole cycles (10 substeps) it advanced in one call."""

    advanced = 0

    def advance(self, dt_s, torque_steps_nm):
        self.advanced += len(torque_steps_nm[0]) == 10
        super().advance(dt_s, torque_steps_nm)


class _StepByStep:
    """`inner` without its whole-cycle `advance`: SimBench steps it substep by substep."""

    def __init__(self, inner: FreeMotorPlant) -> None:
        self._inner = inner

    def __getattr__(self, name: str):
        if name == "advance":
            raise AttributeError(name)
        return getattr(self._inner, name)


def _torque_script(make_bench, plant, modes: tuple[int, ...]) -> list[tuple[int, bytes]]:
    """Drives in `modes` (CST: a torque square wave; CSV: a speed one) by SDO, 120 SYNCs;
    every frame the bench sent, and the shafts' final state."""
    count = len(modes)
    raw = make_bench([VirtualEpos4(n, n - 1) for n in range(1, count + 1)], plant)
    raw.nmt(NmtCommand.START)
    for n, mode in enumerate(modes, start=1):
        raw.write(n, 0x6060, 0, mode, 1)
        for controlword in (0x06, 0x07, 0x0F):
            raw.write(n, 0x6040, 0, controlword, 2)
    for k in range(120):
        sign = 1 if (k // 30) % 2 == 0 else -1
        for n, mode in enumerate(modes, start=1):
            if mode == Mode.CST:
                raw.write(n, 0x6071, 0, sign * 40 * n, 2, signed=True)
            else:
                raw.write(n, 0x60FF, 0, sign * 300 * n, 4, signed=True)
        raw.sync()
    shafts = [(plant.axis_position_rad(i), plant.axis_velocity_rad_s(i)) for i in range(count)]
    return [(m.arbitration_id, bytes(m.data)) for m in raw.frames] + [(-1, repr(shafts).encode())]


@pytest.mark.parametrize("modes", [(Mode.CST, Mode.CST, Mode.CST), (Mode.CST, Mode.CSV, Mode.CST)],
                         ids=["all-torque", "one-speed-loop"])
def test_a_cycle_in_one_plant_call_gives_the_same_frames_as_substep_by_substep(make_bench,
                                                                               modes) -> None:
    """Where every drive knows its torques for the cycle (CST) the plant runs the cycle in one
    call; where one closes a loop in the drive (CSV) the bench steps it substep by substep
    with the others' planned torques. Either way: bit for bit what stepping always gives."""
    whole = _Counted([FreeMotorParams(coulomb_nm=1e-4)] * len(modes))
    fused = _torque_script(make_bench, whole, modes)
    stepped = _torque_script(make_bench, _StepByStep(
        FreeMotorPlant([FreeMotorParams(coulomb_nm=1e-4)] * len(modes))), modes)
    assert fused == stepped
    all_torque = Mode.CSV not in modes
    assert (whole.advanced >= 120) if all_torque else whole.advanced == 0
    assert abs(eval(fused[-1][1])[0][1]) > 1.0  # the shafts did move
