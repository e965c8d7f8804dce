"""SimBench: every virtual device and the plant behind one python-can bus.

`handle(msg)` dispatches one frame. SYNC runs one communication cycle: synchronous RPDO data
is applied, the plant advances by exactly one cycle period (0x1006 / 0x60C2 of the first device
that has one, else `default_cycle_period_s`) in `substeps` inner steps in which each drive
computes its torque, then every device refreshes its process data and sends the TPDOs due.
Where every drive knows its torques for the whole cycle (CST, disabled) and the plant is a
SubstepPlant, the substeps run in one plant call, bit for bit the same as one at a time.
NMT, SDO and RPDO frames are handled at once. In lock-step the node time base (heartbeats,
event timers, fault times) is the simulated time advanced by SYNC; with `realtime` it is the
wall clock since power-on. `poll()` handles pending frames without blocking (one thread pumps
both ends); `serve(stop)` blocks on the bus until stopped (an independent master).

A lock-step bench served to another process (`serve`) whose master falls silent - no SYNC
for MASTER_SILENCE_S of wall time after it had sent some - runs on by itself in real time,
as a real bench's physics does without its master: cycles without TPDOs at the wall-clock
pace, so the drives' heartbeat consumers notice the master is gone and stop the drives; the
next SYNC returns it to lock-step. In-process runs are never free-running.

Hot path: on a bus that passes data frames as tuples (protocols.frames: the direct
in-process bus) frames go both ways without a can.Message; on any other bus they are sent
through one reused can.Message (python-can's send copies or serialises it at once). Bound
methods are cached, and the SYNC path allocates no dicts.
"""

from __future__ import annotations

import logging
import os
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from functools import partial

import can

from protocols import cobid, nmt
from protocols.errors import RunAbortedError
from protocols.frames import DataFrame, frame_channel
from protocols.nmt import NmtCommand
from sim.faults import LINK_FAULTS, FaultInjection, FaultKind, FaultyLink, garbage_frames
from sim.plant import FaultablePlant, Plant, PlantLimitError, SubstepPlant
from sim.virtual_device import VirtualDevice, VirtualDrive

Route = tuple[Callable[[bytes], None], Callable[[int], None]]
log = logging.getLogger(__name__)
_SERVE_POLL_S = 0.05  # how often serve() looks at its stop event
_REALTIME_TICK_S = 0.001  # heartbeat resolution in real time
MASTER_SILENCE_S = 1.0
"""Wall time without SYNC after which a served lock-step bench runs on by itself (s)."""


class ServedBusError(RunAbortedError):
    """The bus a served simulated bench listens on failed (its server or adapter is gone)."""

    def __init__(self, bus: can.BusABC, error: BaseException) -> None:
        detail = str(error).strip().splitlines()[0] if str(error).strip() else ""
        super().__init__(f"bus {bus.channel_info}: {type(error).__name__} {detail}".rstrip())


class SimBench:
    """The simulated side of a bench: devices (unique node-IDs, one drive per axis), a plant."""

    def __init__(self, bus: can.BusABC, devices: Sequence[VirtualDevice], plant: Plant, *,
                 substeps: int = 10, default_cycle_period_s: float = 0.001,
                 realtime: bool = False, faults: Iterable[FaultInjection] = ()) -> None:
        if substeps < 1:
            raise ValueError(f"substeps must be >= 1, got {substeps}")
        if default_cycle_period_s <= 0.0:
            raise ValueError(f"default cycle period must be positive, got {default_cycle_period_s}")
        self.bus = bus
        self.plant = plant
        self.devices = tuple(devices)
        self.substeps = substeps
        self.realtime = realtime
        self.time_ns = 0
        self.cycles = 0
        self._default_period_ns = round(default_cycle_period_s * 1e9)
        self._by_node = {d.node.node_id: d for d in self.devices}
        if len(self._by_node) != len(self.devices):
            raise ValueError("two virtual devices share a node-ID")
        for device in self.devices:
            device.bind(plant)
            device.node.attach(self._send, self._rebuild_routes)
        drives = tuple(d for d in self.devices if isinstance(d, VirtualDrive))
        if len({d.axis for d in drives}) != len(drives):
            raise ValueError("two virtual drives drive the same plant axis")
        self._drives = drives
        self._torques = [0.0] * len(plant.axes)
        self._idle_series = tuple([0.0] * substeps for _ in plant.axes)  # undriven axes
        self._advance = plant.advance if isinstance(plant, SubstepPlant) else None
        nodes = tuple(d.node for d in self.devices)
        self._nodes = nodes
        self._apply_rpdos = tuple(n.pdos.apply_sync_rpdos for n in nodes)
        self._transmit_tpdos = tuple(n.pdos.transmit_sync_tpdos for n in nodes)
        self._begin_cycles = tuple(d.begin_cycle for d in self.devices)
        self._end_cycles = tuple(d.end_cycle for d in self.devices)
        self._periods = tuple(d.cycle_period_ns for d in self.devices)
        self._substeps = range(substeps)
        self._faults: list[FaultInjection] = []
        self._links: list[FaultyLink] = []
        self._signals: list[int] = []  # signals still to deliver, one per frame handled
        for fault in faults:
            self.inject(fault)
        self._routes: dict[int, tuple[Route, ...]] = {}
        self._message = can.Message(is_extended_id=False)
        channel = frame_channel(bus)
        self._send_data = None if channel is None else channel.send_data
        self._recv_frame: Callable[[], can.Message | DataFrame | None] = (
            partial(bus.recv, 0.0) if channel is None else channel.recv_frame)
        self._powered = False
        self._wall_start_ns = 0
        self._last_sync_wall_s: float | None = None

    @property
    def time_s(self) -> float:
        """The devices' time base (s): simulated, or wall clock since power-on in real time."""
        return self.time_ns * 1e-9

    def device(self, node_id: int) -> VirtualDevice:
        """The virtual device with `node_id`."""
        try:
            return self._by_node[node_id]
        except KeyError:
            raise KeyError(f"no virtual device with node-ID {node_id}") from None

    def power_on(self) -> None:
        """Boot every device (boot-up frames); poll() and serve() do it on first use."""
        if self._powered:
            return
        self._powered = True
        self._wall_start_ns = time.monotonic_ns()
        for node in self._nodes:
            node.boot()

    def _send(self, cob_id: int, data: bytes) -> None:
        """One standard data frame: a tuple where the bus takes one (protocols.frames), else
        the bench's one reused Message (every python-can interface copies what it sends)."""
        try:
            if self._send_data is not None:
                self._send_data(cob_id, data)
                return
            message = self._message
            message.arbitration_id = cob_id
            # python-can annotates Message.data as bytearray, yet its interfaces take any
            # bytes (Message() converts them); bytes keep the virtual bus's deepcopy ~3x
            # cheaper.
            message.data = data  # type: ignore[assignment]
            message.dlc = len(data)
            self.bus.send(message)
        except Exception as error:  # each interface raises its own kinds
            raise ServedBusError(self.bus, error) from error

    def _rebuild_routes(self) -> None:
        routes: dict[int, list[Route]] = {}
        for node in self._nodes:
            if node.silent:
                continue
            for cob_id, handler in node.routes().items():
                routes.setdefault(cob_id, []).append((handler, node.pdos.transmit_events))
        self._routes = {cob_id: tuple(entries) for cob_id, entries in routes.items()}

    def _send_error_frame(self) -> None:
        try:
            self.bus.send(can.Message(is_error_frame=True, is_extended_id=False))
        except Exception as error:  # as in _send
            raise ServedBusError(self.bus, error) from error

    def handle(self, msg: can.Message) -> None:
        """Dispatch one received frame (then deliver a pending injected signal)."""
        if not (msg.is_extended_id or msg.is_remote_frame or msg.is_error_frame):
            self._dispatch(msg.arbitration_id, bytes(msg.data))
        if self._signals:
            self._deliver_signal()

    def _deliver_signal(self) -> None:
        """The next injected signal of a SIGNAL fault (one per frame handled)."""
        os.kill(os.getpid(), self._signals.pop(0))

    def _dispatch(self, cob_id: int, data: bytes) -> None:
        """One standard data frame to SYNC, NMT or the nodes that listen to `cob_id`."""
        if cob_id == cobid.SYNC:
            self._sync()
        elif cob_id == cobid.NMT:
            self._nmt(data)
        else:
            entries = self._routes.get(cob_id)
            if entries is not None:
                now = self.time_ns
                for handler, events in entries:
                    handler(data)
                    events(now)

    def _nmt(self, data: bytes) -> None:
        try:
            command, node_id = nmt.decode_nmt(data)
        except ValueError:
            return
        for node in self._nodes:
            if not node.silent and nmt.is_addressed(node_id, node.node_id):
                node.nmt(command)

    def _cycle_period_ns(self) -> int:
        for period in self._periods:
            value = period()
            if value:
                return value
        return self._default_period_ns

    def _sync(self) -> None:
        """One communication cycle (see the module docstring)."""
        self._last_sync_wall_s = time.monotonic()
        for link in self._links:
            link.release()
        for apply in self._apply_rpdos:
            apply()
        self._cycle(transmit=True)

    def _cycle(self, transmit: bool) -> None:
        """Devices and plant through one cycle period; the TPDOs due when `transmit` (a
        SYNC came)."""
        period_ns = self._cycle_period_ns()
        dt_s = period_ns * 1e-9
        for begin in self._begin_cycles:
            begin(dt_s)
        self._advance_plant(dt_s / self.substeps)
        if not self.realtime:
            self.time_ns += period_ns
        for end in self._end_cycles:
            end()
        now = self.time_ns
        if transmit:
            for send_tpdos in self._transmit_tpdos:
                send_tpdos(now)
        self.cycles += 1
        if not self.realtime:
            self._tick(now)

    def run_without_master(self, cycles: int) -> None:
        """`cycles` cycle periods of devices and plant with no master on the bus (no SYNC,
        so no TPDOs): what the devices do by themselves once it is gone - their heartbeat
        consumers notice and they perform their fault reactions (the fault campaign)."""
        for _ in range(cycles):
            self._cycle(transmit=False)

    def _advance_plant(self, h_s: float) -> None:
        """The cycle's substeps of `h_s` (s): in one plant call where every drive knows its
        torques for the whole cycle (torque modes, disabled drives), else substep by substep
        with the drives whose torque follows the plant asked at each one."""
        drives, count, advance = self._drives, self.substeps, self._advance
        try:
            planned = [drive.torque_steps(h_s, count) for drive in drives]
            series: list[Sequence[float]] = list(self._idle_series)
            for drive, steps in zip(drives, planned, strict=True):
                if steps is None:
                    advance = None
                else:
                    series[drive.axis] = steps
            if advance is not None:
                advance(h_s, series)
            else:
                self._step_each(h_s, planned)
        except PlantLimitError as error:
            log.warning("plant limit at %.4f s: %s", self.time_s, error)
            for drive in drives:
                if error.axis is None or drive.axis == error.axis:
                    drive.raise_fault(error.emcy_code)

    def _step_each(self, h_s: float, planned: list[list[float] | None]) -> None:
        """Substep by substep: planned torques where a drive gave them, torque_nm otherwise."""
        torques, step = self._torques, self.plant.step
        known = [(d.axis, steps) for d, steps in zip(self._drives, planned, strict=True)
                 if steps is not None]
        live = [(d.axis, d.torque_nm) for d, steps in zip(self._drives, planned, strict=True)
                if steps is None]
        for k in self._substeps:
            for axis, steps in known:
                torques[axis] = steps[k]
            for axis, torque_nm in live:
                torques[axis] = torque_nm(h_s)
            step(h_s, torques)

    def _tick(self, now_ns: int) -> None:
        """Advance every node's time base; start the injected faults that are due."""
        self.time_ns = now_ns
        faults = self._faults
        while faults and faults[0].at_ns <= now_ns:
            self._inject(faults.pop(0))
        for node in self._nodes:
            node.tick(now_ns)

    def _inject(self, fault: FaultInjection) -> None:
        kind = fault.kind
        log.warning("fault injected at %.4f s: %s", self.time_s, fault)
        if kind is FaultKind.SIGNAL:
            self._signals = [fault.signum] * (fault.count - 1)
            os.kill(os.getpid(), fault.signum)
            return
        if kind is FaultKind.PLANT:
            assert isinstance(self.plant, FaultablePlant)
            self.plant.inject_fault(fault.plant_fault)
            return
        assert fault.node_id is not None
        node = self._by_node[fault.node_id].node
        if kind is FaultKind.SILENT:
            node.silent = True
            self._rebuild_routes()
        elif kind is FaultKind.HEARTBEAT_STOP:
            node.heartbeat_enabled = False
        elif kind is FaultKind.DRIVE_FAULT:
            self._by_node[fault.node_id].raise_fault(fault.emcy_code)
        elif kind is FaultKind.RESET:
            node.nmt(NmtCommand.RESET_NODE)
        elif kind is FaultKind.SDO_MUTE:
            node.sdo_mute = True
        elif kind is FaultKind.GARBAGE:
            for cob_id, data in garbage_frames(fault):
                self._send(cob_id, data)
        else:
            link = FaultyLink(fault, self._send, self._send_error_frame)
            self._links.append(link)
            node.attach(link, self._rebuild_routes)

    def inject(self, fault: FaultInjection) -> None:
        """Schedule a fault; one whose time has passed starts at the next tick."""
        if fault.kind is FaultKind.PLANT:
            faults = getattr(self.plant, "plant_faults", ())
            if fault.plant_fault not in faults:
                raise ValueError(f"plant fault {fault.plant_fault!r}: this plant has "
                                 f"{', '.join(faults) or 'none'}")
        elif fault.node_id is not None and fault.node_id not in self._by_node:
            raise ValueError(f"fault injected on node {fault.node_id}, which is not on the bench")
        assert fault.kind not in LINK_FAULTS or fault.node_id is not None
        self._faults = sorted([*self._faults, fault], key=lambda f: f.at_ns)

    def _realtime_tick(self) -> None:
        if self.realtime:
            self._tick(time.monotonic_ns() - self._wall_start_ns)

    def poll(self) -> int:
        """Handle every frame already received, without blocking; returns how many."""
        self.power_on()
        recv, dispatch, handle, count = self._recv_frame, self._dispatch, self.handle, 0
        while (item := recv()) is not None:
            if isinstance(item, tuple):  # a DataFrame (protocols.frames): no Message built
                dispatch(item[1], item[2])
                if self._signals:
                    self._deliver_signal()
            else:
                handle(item)
            count += 1
        self._realtime_tick()
        return count

    def serve(self, stop: threading.Event) -> None:
        """Handle frames as they arrive until `stop` is set; run on in real time while a
        lock-step master is silent (module docstring)."""
        self.power_on()
        recv, handle = self._receive, self.handle
        timeout = _REALTIME_TICK_S if self.realtime else _SERVE_POLL_S
        while not stop.is_set():
            msg = recv(timeout)
            if msg is not None:
                handle(msg)
            self._realtime_tick()
            if self._master_silent():
                self._run_on(stop)

    def _receive(self, timeout_s: float) -> can.Message | None:
        """The next frame of a served bench; ServedBusError when the bus itself fails."""
        try:
            return self.bus.recv(timeout_s)
        except Exception as error:  # each interface raises its own kinds
            raise ServedBusError(self.bus, error) from error

    def _master_silent(self) -> bool:
        """Lock-step, a master sent SYNCs, and none for MASTER_SILENCE_S (wall time)."""
        last = self._last_sync_wall_s
        return (not self.realtime and last is not None
                and time.monotonic() - last > MASTER_SILENCE_S)

    def _run_on(self, stop: threading.Event) -> None:
        """Cycles without SYNC at the wall-clock pace until a SYNC comes (or `stop`)."""
        log.warning("no SYNC for %.1f s: the bench runs on in real time", MASTER_SILENCE_S)
        due = time.monotonic()
        while not stop.is_set():
            msg = self._receive(max(0.0, due - time.monotonic()))
            if msg is not None:
                self.handle(msg)
                if not self._master_silent():  # that was a SYNC
                    log.warning("SYNC again at %.4f s: lock-step", self.time_s)
                    return
                continue
            self._cycle(transmit=False)
            due += self._cycle_period_ns() * 1e-9
