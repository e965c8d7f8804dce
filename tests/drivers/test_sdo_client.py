"""SdoClient against canopen's LocalNode SDO server and against hand-written misbehaving servers."""

from __future__ import annotations

import time
from collections.abc import Iterator

import can
import canopen
import pytest
from canopen import objectdictionary as odt

from drivers.errors import BusTimeout, SdoAbortError
from drivers.network import MasterNetwork
from drivers.sdo_client import SdoClient
from protocols.sdo import (
    SdoAbortCode,
    SdoKind,
    decode_sdo,
    encode_upload_response_segmented,
    encode_upload_segment_response,
)

NODE_ID = 5
NAME = "StiffBench test node with a long name"


def variable(index: int, data_type: int, access: str, default: object = None,
             low: int | None = None, high: int | None = None) -> odt.ODVariable:
    var = odt.ODVariable(f"object 0x{index:04X}", index)
    var.data_type, var.access_type, var.default, var.min, var.max = (
        data_type, access, default, low, high)
    return var


def dictionary(*, device_side: bool) -> odt.ObjectDictionary:
    """Test OD; the device's copy lacks 0x2100 and has 0x2004 read-only, the master's does not."""
    od = odt.ObjectDictionary()
    od.node_id = NODE_ID
    objects = [
        variable(0x1000, odt.UNSIGNED32, "ro", 0x00020192),
        variable(0x1008, odt.VISIBLE_STRING, "ro", NAME),
        variable(0x2000, odt.DOMAIN, "rw"),
        variable(0x2001, odt.INTEGER16, "rw", 0, -100, 100),
        variable(0x2003, odt.UNSIGNED32, "wo", 0),
        variable(0x2004, odt.UNSIGNED8, "ro" if device_side else "rw", 0),
    ]
    if not device_side:
        objects.append(variable(0x2100, odt.UNSIGNED8, "rw", 0))
    for obj in objects:
        od.add_object(obj)
    return od


@pytest.fixture
def server(channel: str) -> Iterator[canopen.LocalNode]:
    """A canopen LocalNode served by its own Network (notifier thread) on the channel."""
    network = canopen.Network()
    network.NOTIFIER_CYCLE = 0.02  # so that disconnect() stops its thread at once
    network.connect(interface="virtual", channel=channel)
    node = canopen.LocalNode(NODE_ID, dictionary(device_side=True))
    network.add_node(node)
    yield node
    network.disconnect()


@pytest.fixture
def master(channel: str) -> Iterator[tuple[SdoClient, list[can.Message]]]:
    """SDO client on a MasterNetwork (no idle hook: the server runs in its own thread)."""
    bus = can.Bus(interface="virtual", channel=channel)
    sent: list[can.Message] = []
    network = MasterNetwork(bus, on_frame=lambda msg, tx: sent.append(msg) if tx else None)
    yield SdoClient(network, NODE_ID, dictionary(device_side=False), timeout_s=0.5), sent
    bus.shutdown()


def test_expedited_read_and_write(server, master):
    sdo, _ = master
    assert sdo.read(0x1000) == 0x00020192
    sdo.write(0x2001, 0, -42)
    assert sdo.read(0x2001) == -42
    assert server.sdo[0x2001].raw == -42


def test_segmented_upload_and_download(server, master):
    sdo, _ = master
    assert sdo.read(0x1008) == NAME
    blob = bytes(range(40))
    sdo.write(0x2000, 0, blob)
    assert server.get_data(0x2000, 0) == blob
    assert sdo.read(0x2000) == blob


def test_device_abort_names_code_meaning_and_object(server, master):
    sdo, _ = master
    with pytest.raises(SdoAbortError, match=r"node 5: SDO abort 0x06020000 \(object does not "
                                            r"exist\) at 0x2100:00$") as error:
        sdo.read(0x2100)
    assert not error.value.local
    with pytest.raises(SdoAbortError, match="0x06010002"):
        sdo.write(0x2004, 0, 1)


@pytest.mark.parametrize(("call", "code"), [
    (lambda sdo: sdo.read(0x2999), SdoAbortCode.OBJECT_DOES_NOT_EXIST),
    (lambda sdo: sdo.read(0x2001, 3), SdoAbortCode.SUB_INDEX_DOES_NOT_EXIST),
    (lambda sdo: sdo.write(0x1000, 0, 1), SdoAbortCode.WRITE_OF_READ_ONLY),
    (lambda sdo: sdo.read(0x2003), SdoAbortCode.READ_OF_WRITE_ONLY),
    (lambda sdo: sdo.write(0x2001, 0, 101), SdoAbortCode.VALUE_TOO_HIGH),
    (lambda sdo: sdo.write(0x2001, 0, -101), SdoAbortCode.VALUE_TOO_LOW),
    (lambda sdo: sdo.write(0x2004, 0, 256), SdoAbortCode.VALUE_RANGE_EXCEEDED),
])
def test_bad_requests_are_refused_before_the_bus(master, call, code):
    sdo, sent = master
    with pytest.raises(SdoAbortError) as error:
        call(sdo)
    assert error.value.code == code and error.value.local
    assert "not sent" in str(error.value)
    assert sent == []


def test_timeout_sends_abort_and_raises(master):
    sdo, sent = master  # no server on the channel
    started = time.monotonic()
    with pytest.raises(BusTimeout, match="node 5 to answer SDO at 0x1000:00"):
        sdo.read(0x1000)
    assert time.monotonic() - started >= 0.5
    abort = decode_sdo(bytes(sent[-1].data), is_request=True)
    assert sent[-1].arbitration_id == 0x605
    assert (abort.kind, abort.index, abort.abort_code) == (SdoKind.ABORT, 0x1000,
                                                           SdoAbortCode.TIMEOUT)


class RepeatedToggleServer:
    """Answers an upload of 0x1008 segmented, but repeats the toggle bit of the first segment."""

    def __init__(self, bus: can.BusABC) -> None:
        self.bus = bus
        self.requests: list[SdoKind] = []

    def poll(self) -> int:
        handled = 0
        while (msg := self.bus.recv(0.0)) is not None:
            handled += 1
            request = decode_sdo(bytes(msg.data), is_request=True)
            self.requests.append(request.kind)
            if request.kind is SdoKind.INITIATE_UPLOAD:
                self.answer(encode_upload_response_segmented(0x1008, 0, 14))
            elif request.kind is SdoKind.UPLOAD_SEGMENT_REQUEST:
                self.answer(encode_upload_segment_response(False, b"segment", False))
        return handled

    def answer(self, data: bytes) -> None:
        self.bus.send(can.Message(arbitration_id=0x585, data=data, is_extended_id=False))


def test_repeated_toggle_bit_aborts_the_transfer(bus_pair):
    master_bus, device_bus = bus_pair
    device = RepeatedToggleServer(device_bus)
    sdo = SdoClient(MasterNetwork(master_bus, idle=device.poll), NODE_ID,
                    dictionary(device_side=False))
    with pytest.raises(SdoAbortError, match=r"0x05030000.*toggle bit repeated") as error:
        sdo.read(0x1008)
    assert error.value.local
    device.poll()
    assert device.requests == [SdoKind.INITIATE_UPLOAD, SdoKind.UPLOAD_SEGMENT_REQUEST,
                               SdoKind.UPLOAD_SEGMENT_REQUEST, SdoKind.ABORT]
