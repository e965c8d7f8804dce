"""The direct in-process bus: an ordinary python-can bus that hands frames over in order,
without copies, to every other bus on its channel; standard data frames as one shared tuple
where both ends take them (protocols.frames)."""

from __future__ import annotations

import itertools
import threading
import time

import can
import pytest

_names = itertools.count()


@pytest.fixture
def trio():
    """Three buses on one fresh direct channel, shut down after the test."""
    channel = f"direct-test-{next(_names)}"
    buses = [can.Bus(interface="direct", channel=channel) for _ in range(3)]
    yield buses
    for bus in buses:
        bus.shutdown()


def frame(cob_id: int, data: bytes = b"\x01\x02") -> can.Message:
    """A data frame carrying immutable bytes, as the project's senders send them."""
    message = can.Message(arbitration_id=cob_id, dlc=len(data), is_extended_id=False)
    message.data = data  # type: ignore[assignment]
    return message


def test_every_other_bus_gets_every_frame_in_order_and_the_sender_none(trio):
    a, b, c = trio
    for cob_id in (0x080, 0x181, 0x201):
        a.send(frame(cob_id))
    for receiver in (b, c):
        assert [receiver.recv(0.0).arbitration_id for _ in range(3)] == [0x080, 0x181, 0x201]
        assert receiver.recv(0.0) is None
    assert a.recv(0.0) is None


def test_receivers_get_their_own_message_sharing_immutable_data(trio):
    a, b, c = trio
    sent = frame(0x181, b"\x10\x20\x30")
    a.send(sent)
    got_b, got_c = b.recv(0.0), c.recv(0.0)
    assert got_b is not sent and got_b is not got_c and got_b.is_rx
    assert got_b.data is sent.data and bytes(got_c.data) == b"\x10\x20\x30"
    sent.arbitration_id = 0x281  # the sender reuses its Message: what was received stays
    assert got_b.arbitration_id == 0x181


def test_mutable_data_is_copied_once(trio):
    a, b, _ = trio
    data = bytearray(b"\x01\x02")
    message = frame(0x181)
    message.data = data
    a.send(message)
    data[0] = 0xFF
    assert bytes(b.recv(0.0).data) == b"\x01\x02"


def test_filters_timeouts_and_a_reader_in_another_thread(trio):
    a, b, c = trio
    b.set_filters([{"can_id": 0x181, "can_mask": 0x7FF}])
    a.send(frame(0x080))
    a.send(frame(0x181))
    assert b.recv(0.0).arbitration_id == 0x181
    started = time.monotonic()
    assert [c.recv(0.0).arbitration_id for _ in range(2)] == [0x080, 0x181]
    assert c.recv(0.05) is None
    assert time.monotonic() - started >= 0.05
    got: list[can.Message] = []
    reader = threading.Thread(target=lambda: got.append(c.recv(2.0)))
    reader.start()
    time.sleep(0.01)
    a.send(frame(0x701, b"\x05"))
    reader.join()
    assert got[0].arbitration_id == 0x701


def test_a_bus_that_shut_down_gets_nothing_more(trio):
    a, b, c = trio
    c.shutdown()
    a.send(frame(0x181))
    assert b.recv(0.0) is not None and c._queue == type(c._queue)()


def test_a_data_frame_is_one_tuple_shared_by_every_receiver(trio):
    a, b, c = trio
    stamp = a.send_data(0x181, b"\x01\x02")
    got_b, got_c = b.recv_frame(), c.recv_frame()
    assert got_b is got_c and got_b == (stamp, 0x181, b"\x01\x02")
    assert a.recv_frame() is None and b.recv_frame() is None
    assert abs(stamp - time.time()) < 5.0  # the wall clock, as python-can stamps frames


def test_recv_makes_a_message_of_a_tuple_and_both_kinds_keep_their_order(trio):
    a, b, _ = trio
    a.send_data(0x181, bytearray(b"\x07"))  # mutable data is copied into the tuple once
    a.send(frame(0x080, b""))
    a.send_data(0x201, b"\x08\x09")
    first = b.recv(0.0)
    assert isinstance(first, can.Message) and type(first.data) is bytes
    assert (first.arbitration_id, first.data, first.dlc, first.is_extended_id, first.is_rx,
            first.is_remote_frame, first.is_error_frame, first.is_fd) == \
        (0x181, b"\x07", 1, False, True, False, False, False)
    second = b.recv_frame()
    assert isinstance(second, can.Message) and second.arbitration_id == 0x080
    assert b.recv_frame()[1:] == (0x201, b"\x08\x09")


def test_filters_hold_for_tuple_frames(trio):
    a, b, _ = trio
    b.set_filters([{"can_id": 0x181, "can_mask": 0x7FF}])
    a.send_data(0x080, b"")
    a.send_data(0x181, b"\x01")
    got = b.recv_frame()
    assert isinstance(got, can.Message) and got.arbitration_id == 0x181
    assert b.recv_frame() is None
