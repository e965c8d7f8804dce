"""PDO remapping over SDO in pre-operational, the CiA 301 way, writing only what the OD has.

Sequence per PDO: COB-ID invalid (bit 31), mapping count 0, entries, count, transmission type,
COB-ID valid. The mapped objects' types come from the node's OD; objects that cannot be mapped
or mappings longer than 64 bits are refused locally before any frame is sent.
"""

from __future__ import annotations

from collections.abc import Sequence
from enum import Enum

from drivers.errors import SdoAbortError
from drivers.sdo_client import SdoClient
from protocols.cobid import rpdo_cob_id, tpdo_cob_id
from protocols.datatypes import SIZES
from protocols.od import find_variable
from protocols.pdo import (
    COB_ID_INVALID,
    COB_ID_MASK,
    MAPPING_OFFSET,
    MAX_BITS,
    RPDO_COMM_BASE,
    TPDO_COMM_BASE,
    PdoEntry,
    PdoLayout,
)
from protocols.sdo import SdoAbortCode

_COB_ID_SUB = 1
_TRANSMISSION_TYPE_SUB = 2


class PdoKind(Enum):
    """Direction of a PDO seen from the device: it receives RPDOs and transmits TPDOs."""

    RPDO = RPDO_COMM_BASE
    TPDO = TPDO_COMM_BASE

    def comm_index(self, n: int) -> int:
        """Communication parameter index of PDO `n` (1..4)."""
        return self.value + n - 1

    def cob_id(self, n: int, node_id: int) -> int:
        """Predefined-connection-set COB-ID of PDO `n` of node `node_id`."""
        return (rpdo_cob_id if self is PdoKind.RPDO else tpdo_cob_id)(n, node_id)


def layout_for(sdo: SdoClient, kind: PdoKind, n: int,
               objects: Sequence[tuple[int, int]], transmission_type: int) -> PdoLayout:
    """Layout of PDO `n` mapping `objects` ((index, sub) pairs), types from the node's OD.

    Refuses locally (SdoAbortError, nothing sent) when an object is missing, not mappable,
    or the mapping exceeds 64 bits.
    """
    comm_index = kind.comm_index(n)
    entries: list[PdoEntry] = []
    for index, sub in objects:
        if not sdo.variable(index, sub).pdo_mappable:
            raise SdoAbortError(sdo.node_id, comm_index + MAPPING_OFFSET, len(entries) + 1,
                                SdoAbortCode.CANNOT_BE_MAPPED,
                                f"0x{index:04X}:{sub:02X} is not PDO-mappable, not sent")
        data_type = sdo.data_type(index, sub)
        entries.append(PdoEntry(index, sub, 8 * SIZES[data_type], data_type))
    bits = sum(entry.bits for entry in entries)
    if bits > MAX_BITS:
        raise SdoAbortError(sdo.node_id, comm_index + MAPPING_OFFSET, 0,
                            SdoAbortCode.PDO_LENGTH_EXCEEDED, f"{bits} bits mapped, not sent")
    return PdoLayout(kind.cob_id(n, sdo.node_id), transmission_type, tuple(entries))


def configure_pdo(sdo: SdoClient, kind: PdoKind, n: int, layout: PdoLayout) -> None:
    """Write `layout` into PDO `n` of the node (node must be pre-operational)."""
    comm_index = kind.comm_index(n)
    mapping_index = comm_index + MAPPING_OFFSET
    current = _invalidate(sdo, comm_index)
    sdo.write(mapping_index, 0, 0)
    entries = layout.mapping_entries()
    for sub, entry in enumerate(entries, start=1):
        sdo.write(mapping_index, sub, entry)
    sdo.write(mapping_index, 0, len(entries))
    transmission = find_variable(sdo.od, comm_index, _TRANSMISSION_TYPE_SUB)
    if transmission is not None and transmission.writable:
        sdo.write(comm_index, _TRANSMISSION_TYPE_SUB, layout.transmission_type)
    kept_flags = current & ~(COB_ID_INVALID | COB_ID_MASK)
    sdo.write(comm_index, _COB_ID_SUB, kept_flags | layout.can_id)


def disable_pdo(sdo: SdoClient, kind: PdoKind, n: int) -> None:
    """Mark PDO `n` invalid (COB-ID bit 31) unless it already is."""
    _invalidate(sdo, kind.comm_index(n))


def _invalidate(sdo: SdoClient, comm_index: int) -> int:
    """Set the COB-ID's invalid bit; returns the COB-ID value read before."""
    current = int(sdo.read(comm_index, _COB_ID_SUB))
    if not current & COB_ID_INVALID:
        sdo.write(comm_index, _COB_ID_SUB, current | COB_ID_INVALID)
    return current
