"""SdoServer: expedited and segmented transfers, protocol errors and their abort codes."""

from __future__ import annotations

import pytest

from protocols import sdo
from protocols.od import EPOS4_EDS_PATH, load_od
from protocols.sdo import SdoAbortCode, SdoKind
from sim.canopen.od_store import ObjectStore
from sim.canopen.sdo_server import SdoServer


@pytest.fixture
def server() -> tuple[SdoServer, ObjectStore, list[sdo.SdoFrame]]:
    store = ObjectStore(load_od(EPOS4_EDS_PATH, 1), 1)
    answers: list[sdo.SdoFrame] = []
    server = SdoServer(store, lambda data: answers.append(sdo.decode_sdo(data, is_request=False)))
    return server, store, answers


def test_expedited_upload_and_download(server):
    srv, store, answers = server
    srv.handle(sdo.encode_initiate_download(0x1017, 0, (100).to_bytes(2, "little")))
    assert answers[-1].kind is SdoKind.DOWNLOAD_RESPONSE and store.get(0x1017) == 100
    srv.handle(sdo.encode_initiate_upload(0x1017, 0))
    assert answers[-1].kind is SdoKind.UPLOAD_RESPONSE_EXPEDITED
    assert answers[-1].payload == (100).to_bytes(2, "little")


def test_segmented_upload_of_a_string(server):
    srv, store, answers = server
    store.set(0x1008, 0, "EPOS4 bench drive")
    srv.handle(sdo.encode_initiate_upload(0x1008, 0))
    assert answers[-1].kind is SdoKind.UPLOAD_RESPONSE_SEGMENTED and answers[-1].size == 17
    data, toggle = b"", False
    while True:
        srv.handle(sdo.encode_upload_segment_request(toggle))
        assert answers[-1].toggle == toggle
        data += answers[-1].payload
        toggle = not toggle
        if answers[-1].last:
            break
    assert data == b"EPOS4 bench drive"


def test_segmented_download_checks_the_announced_size(server):
    srv, _, answers = server
    payload = (1234).to_bytes(4, "little") + b"\x00"
    srv.handle(sdo.encode_initiate_download(0x1006, 0, payload))  # 5 bytes for a U32
    assert answers[-1].kind is SdoKind.ABORT
    assert answers[-1].abort_code == SdoAbortCode.LENGTH_TOO_HIGH


def test_segmented_download_of_a_u32(server):
    srv, store, answers = server
    srv.handle(bytes((0x21,)) + (0x1006).to_bytes(2, "little") + b"\x00"
               + (4).to_bytes(4, "little"))  # initiate segmented download, size 4
    assert answers[-1].kind is SdoKind.DOWNLOAD_RESPONSE
    srv.handle(sdo.encode_download_segment(False, (2500).to_bytes(4, "little"), True))
    assert answers[-1].kind is SdoKind.DOWNLOAD_SEGMENT_RESPONSE and store.get(0x1006) == 2500


def test_toggle_error_and_stray_segments_abort(server):
    srv, store, answers = server
    store.set(0x1008, 0, "a name longer than four")
    srv.handle(sdo.encode_initiate_upload(0x1008, 0))
    srv.handle(sdo.encode_upload_segment_request(True))
    assert answers[-1].abort_code == SdoAbortCode.TOGGLE_BIT and answers[-1].index == 0x1008
    srv.handle(sdo.encode_upload_segment_request(False))  # no transfer any more
    assert answers[-1].abort_code == SdoAbortCode.COMMAND_SPECIFIER


def test_client_abort_ends_the_transfer_silently(server):
    srv, store, answers = server
    store.set(0x1008, 0, "a name longer than four")
    srv.handle(sdo.encode_initiate_upload(0x1008, 0))
    count = len(answers)
    srv.handle(sdo.encode_abort(0x1008, 0, SdoAbortCode.TIMEOUT))
    assert len(answers) == count
    srv.handle(sdo.encode_upload_segment_request(False))
    assert answers[-1].abort_code == SdoAbortCode.COMMAND_SPECIFIER


def test_block_transfer_and_short_frames(server):
    srv, _, answers = server
    srv.handle(bytes((0xA0, 0x00, 0x10, 0x00, 0, 0, 0, 0)))  # block upload initiate
    assert answers[-1].abort_code == SdoAbortCode.COMMAND_SPECIFIER
    count = len(answers)
    srv.handle(b"\x40\x00\x10")  # not 8 bytes: ignored
    assert len(answers) == count
