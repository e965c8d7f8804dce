"""PDO remapping: the CiA 301 order on the wire, and mappings refused before the bus."""

from __future__ import annotations

import pytest

import sim.epos.drive as sim_epos
import sim.plants.free_motor as free_motor
from drivers.canopen_node import CanopenNode
from drivers.errors import SdoAbortError
from drivers.pdo_config import PdoKind, configure_pdo
from protocols.od import EPOS4_EDS_PATH, load_od
from protocols.sdo import SdoAbortCode, SdoKind, decode_sdo


@pytest.fixture
def node(lockstep_bench):
    """(CanopenNode on a virtual EPOS4 in pre-operational, frames it transmitted)."""
    sent = []
    _, network, _ = lockstep_bench(
        [sim_epos.VirtualEpos4(2, 0)], free_motor.FreeMotorPlant([free_motor.FreeMotorParams()]),
        on_frame=lambda msg, tx: sent.append(bytes(msg.data)) if tx else None)
    node = CanopenNode(network, 2, load_od(EPOS4_EDS_PATH, 2))
    node.wait_ready()
    return node, sent


def written(sent: list[bytes]) -> list[tuple[int, int, int]]:
    """(index, sub, value) of every SDO download the master initiated."""
    out = []
    for data in sent:
        frame = decode_sdo(data, is_request=True)
        if frame.kind is SdoKind.INITIATE_DOWNLOAD_EXPEDITED:
            out.append((frame.index, frame.sub, int.from_bytes(frame.payload, "little")))
    return out


def test_remap_follows_the_cia301_sequence(node):
    node, sent = node
    layout = node.pdo_layout(PdoKind.TPDO, 2, [(0x6041, 0), (0x606C, 0)], 1)
    configure_pdo(node.sdo, PdoKind.TPDO, 2, layout)
    assert written(sent) == [
        (0x1801, 1, 0xC0000282),  # invalid first (the node's own flags kept)
        (0x1A01, 0, 0),           # no entries while they change
        (0x1A01, 1, 0x60410010),
        (0x1A01, 2, 0x606C0020),
        (0x1A01, 0, 2),
        (0x1801, 2, 1),           # synchronous, every SYNC
        (0x1801, 1, 0x40000282),  # valid again
    ]


def test_unmappable_object_is_refused_locally(node):
    node, sent = node
    with pytest.raises(SdoAbortError, match=r"0x6076:00 is not PDO-mappable") as error:
        node.pdo_layout(PdoKind.TPDO, 1, [(0x6076, 0)], 1)
    assert error.value.code == SdoAbortCode.CANNOT_BE_MAPPED and sent == []


def test_mapping_longer_than_a_frame_is_refused_locally(node):
    node, sent = node
    objects = [(0x6064, 0), (0x606C, 0), (0x6041, 0)]  # 80 bits
    with pytest.raises(SdoAbortError, match="80 bits mapped") as error:
        node.pdo_layout(PdoKind.TPDO, 1, objects, 1)
    assert error.value.code == SdoAbortCode.PDO_LENGTH_EXCEEDED and sent == []
