"""MasterNetwork: dispatch, tap, idle pumping, timeouts, SYNC freshness, NMT, heartbeat, EMCY."""

from __future__ import annotations

import time
from collections.abc import Iterator

import can
import pytest

from drivers.errors import BusTimeout, HeartbeatLostError
from drivers.network import MasterNetwork
from protocols.emcy import decode_emcy, encode_emcy
from protocols.frames import DataFrame
from protocols.nmt import NmtCommand, NmtState, decode_nmt, encode_heartbeat


@pytest.fixture(params=["virtual", "direct"])
def bus_pair(request: pytest.FixtureRequest, channel: str) -> Iterator[tuple[can.BusABC,
                                                                            can.BusABC]]:
    """(master bus, device bus): python-can's virtual bus, and the direct bus, on which the
    network sends and receives standard data frames as tuples (protocols.frames)."""
    master = can.Bus(interface=request.param, channel=channel)
    device = can.Bus(interface=request.param, channel=channel)
    yield master, device
    master.shutdown()
    device.shutdown()


def frame(cob_id: int, data: bytes = b"", **kwargs: object) -> can.Message:
    return can.Message(arbitration_id=cob_id, data=data, is_extended_id=False, **kwargs)


def test_on_a_direct_bus_frames_go_as_tuples_and_each_tap_sees_its_form(channel: str):
    master_bus = can.Bus(interface="direct", channel=channel)
    device = can.Bus(interface="direct", channel=channel)
    tuples: list[tuple[DataFrame, bool]] = []
    messages: list[tuple[int, bytes, int, bool]] = []
    net = MasterNetwork(master_bus, on_frame=lambda m, tx: messages.append(
        (m.arbitration_id, bytes(m.data), m.dlc, tx)),
        on_data_frame=lambda f, tx: tuples.append((f, tx)))
    got: list[tuple[bytes | bytearray, float]] = []
    net.subscribe(0x181, lambda data, ts: got.append((data, ts)))
    stamp = device.send_data(0x181, b"\x01\x02")
    device.send(frame(0x282, b"\x03"))  # a Message stays one, for on_frame
    assert net.poll(0.5) == 2
    assert got == [(b"\x01\x02", stamp)]
    assert tuples == [((stamp, 0x181, b"\x01\x02"), False)]
    assert messages == [(0x282, b"\x03", 1, False)]
    net.send(0x201, bytearray(b"\x05"))  # made bytes once, as every tuple frame holds
    sent = device.recv_frame()
    assert isinstance(sent, tuple) and sent[1:] == (0x201, b"\x05") and type(sent[2]) is bytes
    assert tuples[-1] == (sent, True)
    master_bus.shutdown()
    device.shutdown()


def test_with_only_on_frame_a_tuple_frame_reaches_it_as_a_message(channel: str):
    master_bus = can.Bus(interface="direct", channel=channel)
    device = can.Bus(interface="direct", channel=channel)
    seen: list[tuple[can.Message, bool]] = []
    net = MasterNetwork(master_bus, on_frame=lambda m, tx: seen.append((m, tx)))
    stamp = device.send_data(0x181, b"\x01")
    assert net.poll(0.5) == 1
    net.send(0x201, b"\x02\x03")
    (received, rx_flag), (sent, tx_flag) = seen
    assert (received.timestamp, received.arbitration_id, bytes(received.data), received.dlc,
            rx_flag) == (stamp, 0x181, b"\x01", 1, False)
    assert (sent.arbitration_id, bytes(sent.data), sent.dlc, tx_flag) == \
        (0x201, b"\x02\x03", 2, True)
    assert not (received.is_extended_id or sent.is_remote_frame or sent.is_error_frame)
    master_bus.shutdown()
    device.shutdown()


def test_frames_reach_their_handler_and_the_tap(bus_pair):
    master_bus, device = bus_pair
    trace: list[tuple[int, bool]] = []
    net = MasterNetwork(master_bus, on_frame=lambda msg, tx: trace.append((msg.arbitration_id,
                                                                            tx)))
    got: list[bytes] = []
    net.subscribe(0x181, lambda data, ts: got.append(bytes(data)))
    device.send(frame(0x181, b"\x01\x02"))
    device.send(frame(0x282, b"\x03"))  # nobody subscribed: only the tap sees it
    assert net.poll(0.5) == 2
    assert got == [b"\x01\x02"]
    net.send(0x201, b"\x05\x06")
    sent = device.recv(0.5)
    assert (sent.arbitration_id, bytes(sent.data), sent.dlc) == (0x201, b"\x05\x06", 2)
    assert trace == [(0x181, False), (0x282, False), (0x201, True)]


def test_remote_frames_are_not_dispatched(bus_pair):
    master_bus, device = bus_pair
    net = MasterNetwork(master_bus)
    got = []
    net.subscribe(0x181, lambda data, ts: got.append(data))
    device.send(frame(0x181, is_remote_frame=True))
    assert net.poll(0.5) == 1
    assert got == []


def test_unsubscribed_cob_id_is_no_longer_routed(bus_pair):
    master_bus, device = bus_pair
    net = MasterNetwork(master_bus)
    got = []
    net.subscribe(0x181, lambda data, ts: got.append(data))
    net.unsubscribe(0x181)
    device.send(frame(0x181, b"\x01"))
    net.poll(0.5)
    assert got == []


def test_wait_until_times_out_with_what_it_waited_for(bus_pair):
    net = MasterNetwork(bus_pair[0])
    started = time.monotonic()
    with pytest.raises(BusTimeout, match=r"timed out after 0\.05 s waiting for the moon"):
        net.wait_until(lambda: False, 0.05, "the moon")
    assert 0.04 < time.monotonic() - started < 1.0


def test_wait_until_gives_up_on_a_stream_of_unrelated_frames(bus_pair):
    """A busy bus must not keep a wait alive past its timeout."""
    master_bus, device = bus_pair
    for _ in range(20000):
        device.send(frame(0x181, b"\x00"))
    net = MasterNetwork(master_bus)
    started = time.monotonic()
    with pytest.raises(BusTimeout):
        net.wait_until(lambda: False, 0.01, "nothing")
    assert time.monotonic() - started < 0.5


class EchoDevice:
    """In-process responder pumped by the master's idle hook: answers 0x601 on 0x581."""

    def __init__(self, bus: can.BusABC) -> None:
        self.bus = bus
        self.calls = 0

    def poll(self) -> int:
        self.calls += 1
        handled = 0
        while (msg := self.bus.recv(0.0)) is not None:
            handled += 1
            if msg.arbitration_id == 0x601:
                self.bus.send(frame(0x581, bytes(msg.data)))
        return handled


def test_idle_hook_pumps_the_other_end_in_the_same_thread(bus_pair):
    master_bus, device_bus = bus_pair
    device = EchoDevice(device_bus)
    net = MasterNetwork(master_bus, idle=device.poll)
    answers = []
    net.subscribe(0x581, lambda data, ts: answers.append(bytes(data)))
    for n in range(100):
        net.send(0x601, bytes([n]))
        net.wait_until(lambda n=n: len(answers) == n + 1, 1.0, "echo")
    assert answers == [bytes([n]) for n in range(100)]
    assert net.poll() == 0 and device.calls > 100


class SlowEchoDevice:
    """An echo that answers a frame on its next poll, after `delay_s` (s) of wall time per
    frame handled: an in-process simulation computing its cycle on a loaded machine."""

    def __init__(self, bus: can.BusABC, delay_s: float) -> None:
        self.bus = bus
        self.delay_s = delay_s
        self.pending: list[bytes] = []

    def poll(self) -> int:
        for data in self.pending:
            self.bus.send(frame(0x581, data))
        self.pending = []
        while (msg := self.bus.recv(0.0)) is not None:
            self.pending.append(bytes(msg.data))
        time.sleep(self.delay_s * len(self.pending))
        return len(self.pending)


def test_a_wait_counts_time_without_progress_not_the_idle_hooks_work(bus_pair):
    """Handling three frames takes 0.12 s, longer than the 0.05 s timeout, but the other end
    never stalls: the wait succeeds; a silent other end still times out."""
    master_bus, device_bus = bus_pair
    net = MasterNetwork(master_bus, idle=SlowEchoDevice(device_bus, 0.04).poll)
    answers: list[bytes] = []
    net.subscribe(0x581, lambda data, ts: answers.append(bytes(data)))
    for n in range(3):
        net.send(0x601, bytes([n]))
    net.wait_until(lambda: len(answers) == 3, 0.05, "three echoes")
    assert answers == [bytes([n]) for n in range(3)]
    with pytest.raises(BusTimeout):
        net.wait_until(lambda: len(answers) == 4, 0.05, "an echo never asked for")


def test_sync_starts_a_cycle_and_fresh_stamps_count_each_tpdo_once(bus_pair):
    master_bus, device = bus_pair
    net = MasterNetwork(master_bus)
    stamps = {0x181: -1, 0x182: -1}

    def on_tpdo(cob_id):
        def handler(data, ts):
            stamps[cob_id] = net.mark_fresh(stamps[cob_id])
        return handler

    for cob_id in stamps:
        net.subscribe(cob_id, on_tpdo(cob_id))
    for cycle in (1, 2):
        net.send_sync()
        assert (net.sync_count, net.fresh_count) == (cycle, 0)
        assert device.recv(0.5).arbitration_id == 0x080
        for cob_id in (0x181, 0x181, 0x182):  # a duplicate TPDO counts once
            device.send(frame(cob_id, b"\x00"))
        net.wait_fresh(2, 0.5)
        net.poll()
        assert net.fresh_count == 2
    with pytest.raises(BusTimeout, match="2 TPDOs of SYNC cycle 3"):
        net.send_sync()
        net.wait_fresh(2, 0.02)


def test_nmt_commands_and_master_heartbeat_on_the_wire(bus_pair):
    master_bus, device = bus_pair
    net = MasterNetwork(master_bus)
    net.nmt(NmtCommand.START, 5)
    net.nmt(NmtCommand.RESET_NODE)
    net.send_heartbeat(0x7F)
    first, second, heartbeat = (device.recv(0.5) for _ in range(3))
    assert decode_nmt(bytes(first.data)) == (NmtCommand.START, 5) and first.arbitration_id == 0
    assert decode_nmt(bytes(second.data)) == (NmtCommand.RESET_NODE, 0)
    assert (heartbeat.arbitration_id, bytes(heartbeat.data)) == (0x77F, b"\x05")


def test_boot_up_and_heartbeats_are_tracked_on_the_callers_time_base(bus_pair):
    master_bus, device = bus_pair
    clock = {"now": 10.0}
    net = MasterNetwork(master_bus, now_s=lambda: clock["now"])
    net.watch_heartbeat(3, timeout_s=0.3)
    device.send(frame(0x703, encode_heartbeat(NmtState.BOOTUP)))
    device.send(frame(0x703, encode_heartbeat(NmtState.PRE_OPERATIONAL)))
    net.poll(0.5)
    net.poll()
    assert net.bootups == {3: 1}
    assert net.nmt_states[3] == NmtState.PRE_OPERATIONAL
    assert net.last_heartbeat_s[3] == 10.0
    clock["now"] = 10.29
    net.check_heartbeats()
    clock["now"] = 10.31
    with pytest.raises(HeartbeatLostError, match=r"node 3: heartbeat lost \(last seen at 10.000"):
        net.check_heartbeats()
    net.unwatch_heartbeat(3)
    net.check_heartbeats()


def test_a_node_never_heard_is_lost_after_the_timeout_from_watch_start(bus_pair):
    clock = {"now": 0.0}
    net = MasterNetwork(bus_pair[0], now_s=lambda: clock["now"])
    net.watch_heartbeat(9, timeout_s=1.0)
    clock["now"] = 0.9
    net.check_heartbeat(9)
    clock["now"] = 1.1
    with pytest.raises(HeartbeatLostError, match="never seen"):
        net.check_heartbeat(9)


def test_emcy_subscription_decodes_the_frame(bus_pair):
    master_bus, device = bus_pair
    net = MasterNetwork(master_bus)
    got = []
    net.subscribe_emcy(4, lambda emcy, ts: got.append(emcy))
    device.send(frame(0x084, encode_emcy(0x8611, 0x81, b"\x01")))
    net.poll(0.5)
    assert got == [decode_emcy(encode_emcy(0x8611, 0x81, b"\x01"))]
    assert got[0].name == "Following error"


def test_short_emcy_still_reports_its_code_and_malformed_heartbeats_are_ignored(bus_pair):
    master_bus, device = bus_pair
    net = MasterNetwork(master_bus)
    got = []
    net.subscribe_emcy(4, lambda emcy, ts: got.append(emcy.error_code))
    device.send(frame(0x084, b"\x30\x82"))  # a device that trims its EMCY frames
    device.send(frame(0x704, b"\x05\x00"))  # two bytes: no heartbeat
    net.poll(0.5)
    net.poll()
    assert got == [0x8230] and 4 not in net.nmt_states
