"""Fixtures of the simulated-device tests: a raw CANopen master on a python-can virtual bus,
and the `canopen` package's master against a SimBench served in a thread.

The raw master (python-can + protocols codecs, no drivers) sends a frame, lets the SimBench
handle it (`poll`, one thread pumps both ends) and collects what the devices answered.
The canopen master (canopen.Network + BaseNode402) is an independent master, as across
processes: SimBench.serve runs in its own thread, and both stop with bounded waits.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import can
import canopen
import pytest
from canopen.sdo.exceptions import SdoAbortedError as CanopenSdoAbortedError

from protocols import sdo
from protocols.cia402 import Mode, State, state_from_statusword
from protocols.emcy import decode_emcy
from protocols.frames import frame_channel
from protocols.nmt import NmtCommand, encode_nmt
from protocols.sdo import SdoKind
from sim.faults import FaultInjection
from sim.plant import Plant
from sim.plants.free_motor import FreeMotorParams, FreeMotorPlant
from sim.simbench import SimBench
from sim.virtual_device import VirtualDevice


class SdoAbortedError(Exception):
    """The device answered an SDO request with an abort frame."""

    def __init__(self, code: int) -> None:
        super().__init__(f"SDO abort 0x{code:08X}")
        self.code = code


class RawMaster:
    """Frames in and out of a SimBench, one request at a time."""

    def __init__(self, bus: can.BusABC, sim: SimBench) -> None:
        self.bus = bus
        self.sim = sim
        self.frames: list[can.Message] = []  # everything the devices sent, in order

    def exchange(self, cob_id: int, data: bytes = b"") -> list[can.Message]:
        """Send one frame, let the bench handle it, return the frames it answered with (on a
        bus that takes tuple frames, protocols.frames, sent as one)."""
        channel = frame_channel(self.bus)
        if channel is not None:
            channel.send_data(cob_id, data)
        else:
            self.bus.send(can.Message(arbitration_id=cob_id, data=data, is_extended_id=False))
        self.sim.poll()
        return self.drain()

    def drain(self) -> list[can.Message]:
        """Frames received since the last call."""
        received = []
        while (msg := self.bus.recv(0.0)) is not None:
            received.append(msg)
        self.frames.extend(received)
        return received

    def sync(self, cycles: int = 1) -> list[can.Message]:
        """Send `cycles` SYNC frames; the frames answered to the last one."""
        answered: list[can.Message] = []
        for _ in range(cycles):
            answered = self.exchange(0x080)
        return answered

    def nmt(self, command: NmtCommand, node_id: int = 0) -> list[can.Message]:
        """Send an NMT command."""
        return self.exchange(0x000, encode_nmt(command, node_id))

    def _sdo(self, node_id: int, request: bytes) -> sdo.SdoFrame:
        answers = [m for m in self.exchange(0x600 + node_id, request)
                   if m.arbitration_id == 0x580 + node_id]
        assert len(answers) == 1, f"{len(answers)} SDO answers to one request"
        frame = sdo.decode_sdo(bytes(answers[0].data), is_request=False)
        if frame.kind is SdoKind.ABORT:
            raise SdoAbortedError(frame.abort_code)
        return frame

    def upload(self, node_id: int, index: int, sub: int = 0) -> bytes:
        """SDO read (expedited or segmented); SdoAbortedError on an abort."""
        frame = self._sdo(node_id, sdo.encode_initiate_upload(index, sub))
        if frame.kind is SdoKind.UPLOAD_RESPONSE_EXPEDITED:
            return frame.payload
        data, toggle = b"", False
        while True:
            segment = self._sdo(node_id, sdo.encode_upload_segment_request(toggle))
            data += segment.payload
            toggle = not toggle
            if segment.last:
                return data

    def download(self, node_id: int, index: int, sub: int, data: bytes) -> None:
        """SDO write (expedited up to 4 bytes, else segmented); SdoAbortedError on an abort."""
        self._sdo(node_id, sdo.encode_initiate_download(index, sub, data))
        if len(data) <= sdo.EXPEDITED_MAX:
            return
        chunks = [data[i:i + sdo.SEGMENT_SIZE] for i in range(0, len(data), sdo.SEGMENT_SIZE)]
        for n, chunk in enumerate(chunks):
            self._sdo(node_id, sdo.encode_download_segment(n % 2 == 1, chunk,
                                                           n == len(chunks) - 1))

    def abort_code(self, call: Callable[..., object], *args: object) -> int:
        """Code of the abort that `call(*args)` (upload, download, read, write) provokes."""
        with pytest.raises(SdoAbortedError) as caught:
            call(*args)
        return caught.value.code

    def write(self, node_id: int, index: int, sub: int, value: int, size: int,
              signed: bool = False) -> None:
        """SDO write of an integer of `size` bytes."""
        self.download(node_id, index, sub, value.to_bytes(size, "little", signed=signed))

    def read(self, node_id: int, index: int, sub: int = 0, signed: bool = False) -> int:
        """SDO read of an integer."""
        return int.from_bytes(self.upload(node_id, index, sub), "little", signed=signed)

    def drive_state(self, node_id: int) -> State:
        """CiA 402 state of a drive, from its statusword read by SDO."""
        return state_from_statusword(self.read(node_id, 0x6041))

    def enable(self, node_id: int, mode: Mode) -> None:
        """Select `mode` and take a drive to OPERATION ENABLED by SDO."""
        self.write(node_id, 0x6060, 0, mode, 1)
        for controlword in (0x06, 0x07, 0x0F):
            self.write(node_id, 0x6040, 0, controlword, 2)
        assert self.drive_state(node_id) is State.OPERATION_ENABLED

    def emcy_codes(self, node_id: int) -> list[int]:
        """Error codes of every EMCY frame a node has sent, in order."""
        return [decode_emcy(bytes(m.data)).error_code for m in self.frames
                if m.arbitration_id == 0x80 + node_id]


@pytest.fixture
def make_bench(channel: str) -> Iterator[Callable[..., RawMaster]]:
    """Factory: RawMaster on a SimBench of `devices` and `plant` (buses closed afterwards)."""
    buses: list[can.BusABC] = []

    def make(devices: Sequence[VirtualDevice], plant: Plant, *, substeps: int = 10,
             faults: Sequence[FaultInjection] = (), realtime: bool = False,
             interface: str = "virtual") -> RawMaster:
        master = can.Bus(interface=interface, channel=channel)
        sim_bus = can.Bus(interface=interface, channel=channel)
        buses.extend((master, sim_bus))
        sim = SimBench(sim_bus, devices, plant, substeps=substeps, faults=faults,
                       realtime=realtime)
        raw = RawMaster(master, sim)
        sim.power_on()
        raw.drain()
        return raw

    yield make
    for bus in buses:
        bus.shutdown()


@dataclass(frozen=True)
class CanopenMaster:
    """The `canopen` package's master of one simulated drive: its node, network and the
    SimBench serving the drive."""

    node: canopen.BaseNode402
    network: canopen.Network
    sim: SimBench

    @staticmethod
    def abort_code(call: Callable[..., object], *args: object) -> int:
        """Code of the SDO abort that `call(*args)` provokes."""
        with pytest.raises(CanopenSdoAbortedError) as caught:
            call(*args)
        return caught.value.code

    @staticmethod
    def wait(predicate: Callable[[], bool], timeout_s: float = 2.0) -> None:
        """Wait (wall clock) until `predicate()` holds."""
        deadline = time.monotonic() + timeout_s
        while not predicate():
            assert time.monotonic() < deadline, "condition not met in time"
            time.sleep(0.005)


@pytest.fixture
def canopen_master(channel: str) -> Iterator[Callable[[VirtualDevice, Path], CanopenMaster]]:
    """Factory: a canopen master with the dictionary `eds_path` on a virtual channel and a
    SimBench serving `drive` (on a free motor named "motor1") in a thread, booted."""
    stops: list[Callable[[], None]] = []

    def make(drive: VirtualDevice, eds_path: Path) -> CanopenMaster:
        network = canopen.Network()
        network.NOTIFIER_CYCLE = 0.05  # s: bounds the wait for its receive thread at disconnect
        network.connect(interface="virtual", channel=channel)
        node = canopen.BaseNode402(drive.node.node_id, str(eds_path))
        network.add_node(node)
        sim_bus = can.Bus(interface="virtual", channel=channel)
        sim = SimBench(sim_bus, [drive], FreeMotorPlant([FreeMotorParams()]))
        booted = threading.Event()
        node.nmt.add_heartbeat_callback(lambda state: booted.set() if state == 0 else None)
        stop = threading.Event()
        server = threading.Thread(target=sim.serve, args=(stop,), name="simbench")
        server.start()

        def shut_down() -> None:
            network.sync.stop()
            stop.set()
            server.join(timeout=2.0)
            network.disconnect()
            sim_bus.shutdown()
            assert not server.is_alive(), "SimBench.serve did not stop"

        stops.append(shut_down)
        assert booted.wait(2.0), "no boot-up frame"
        return CanopenMaster(node, network, sim)

    yield make
    for shut_down in stops:
        shut_down()
