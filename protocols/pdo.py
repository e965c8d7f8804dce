"""CiA 301 PDOs: mapping entries, communication parameters and precompiled frame layouts."""

import struct
from collections.abc import Sequence
from dataclasses import dataclass, field

from canopen.objectdictionary import ObjectDictionary

from protocols import datatypes
from protocols.od import find_variable, initial_value

COB_ID_INVALID = 1 << 31  # PDO does not exist / is disabled
COB_ID_NO_RTR = 1 << 30  # no remote transmission request allowed
COB_ID_MASK = 0x7FF  # 11-bit CAN identifier

TRANSMISSION_SYNC_ACYCLIC = 0  # synchronous, sent/applied at the SYNC after an event
TRANSMISSION_SYNC_MAX = 240  # 1..240: synchronous, every n-th SYNC
TRANSMISSION_EVENT_MANUFACTURER = 254  # event-driven, manufacturer specific
TRANSMISSION_EVENT_PROFILE = 255  # event-driven, device profile specific

MAX_BITS = 64  # data bits in one CAN frame

RPDO_COMM_BASE = 0x1400
RPDO_MAPPING_BASE = 0x1600
TPDO_COMM_BASE = 0x1800
TPDO_MAPPING_BASE = 0x1A00
MAPPING_OFFSET = 0x200  # mapping parameter index = communication parameter index + 0x200


def mapping_entry(index: int, sub: int, bit_length: int) -> int:
    """UNSIGNED32 mapping entry (0x16xx / 0x1Axx sub 1..n): index << 16 | sub << 8 | bits."""
    if not (0 <= index <= 0xFFFF and 0 <= sub <= 0xFF and 0 < bit_length <= MAX_BITS):
        raise ValueError(f"no mapping entry for 0x{index:X}:{sub:X} with {bit_length} bits")
    return (index << 16) | (sub << 8) | bit_length


def split_mapping_entry(entry: int) -> tuple[int, int, int]:
    """(index, sub, bit length) of an UNSIGNED32 mapping entry."""
    return entry >> 16 & 0xFFFF, entry >> 8 & 0xFF, entry & 0xFF


def is_synchronous(transmission_type: int) -> bool:
    """True for SYNC-driven transmission types (0..240)."""
    return 0 <= transmission_type <= TRANSMISSION_SYNC_MAX


@dataclass(frozen=True, slots=True)
class PdoEntry:
    """One mapped object: address, length in bits and CiA 301 data type code."""

    index: int
    sub: int
    bits: int
    data_type: int


class PdoLengthError(ValueError):
    """A PDO frame shorter than its mapping (CiA 301: EMCY 0x8210 on the receiver)."""


@dataclass(frozen=True, slots=True)
class PdoLayout:
    """A PDO's COB-ID (0x14xx/0x18xx sub 1, with bits 31/30), transmission type and mapping.

    pack/unpack run one precompiled little-endian struct call. Only byte-aligned types with a
    struct code map (no 24/40/48/56-bit types); the mapping must fit 64 bits.
    """

    cob_id: int
    transmission_type: int
    entries: tuple[PdoEntry, ...]
    _struct: struct.Struct = field(init=False, repr=False, compare=False)
    _integers_only: bool = field(init=False, repr=False, compare=False)
    can_id: int = field(init=False, repr=False, compare=False)
    """11-bit CAN identifier (set once: read for every frame)."""
    size: int = field(init=False, repr=False, compare=False)
    """Frame data length in bytes."""

    def __post_init__(self) -> None:
        entries = tuple(entry if isinstance(entry, PdoEntry) else PdoEntry(*entry)
                        for entry in self.entries)
        codes = []
        for entry in entries:
            code = datatypes.STRUCT_CODES.get(entry.data_type)
            if code is None or entry.bits != 8 * datatypes.SIZES[entry.data_type]:
                raise ValueError(f"cannot map 0x{entry.index:04X}:{entry.sub:02X}: "
                                 f"{entry.bits} bits of {datatypes.type_name(entry.data_type)}")
            codes.append(code)
        layout = struct.Struct("<" + "".join(codes))
        object.__setattr__(self, "can_id", self.cob_id & COB_ID_MASK)
        if layout.size * 8 > MAX_BITS:
            raise ValueError(f"PDO 0x{self.can_id:03X} maps {layout.size * 8} bits, over 64")
        object.__setattr__(self, "entries", entries)
        object.__setattr__(self, "_struct", layout)
        object.__setattr__(self, "size", layout.size)
        object.__setattr__(self, "_integers_only", not any(
            entry.data_type in datatypes.FLOAT_TYPES for entry in entries))

    @property
    def valid(self) -> bool:
        """False when COB-ID bit 31 disables the PDO."""
        return not self.cob_id & COB_ID_INVALID

    def mapping_entries(self) -> tuple[int, ...]:
        """UNSIGNED32 values for mapping sub-indices 1..n."""
        return tuple(mapping_entry(e.index, e.sub, e.bits) for e in self.entries)

    def pack(self, values: Sequence[int | float]) -> bytes:
        """Frame data from one value per entry, in device units."""
        try:
            return self._struct.pack(*values)
        except struct.error as exc:
            raise ValueError(f"PDO 0x{self.can_id:03X} values {tuple(values)}: {exc}") from None

    def unpack(self, data: bytes | bytearray) -> tuple[int | float, ...]:
        """One value per entry; extra trailing bytes are ignored, as CiA 301 allows."""
        try:
            return self._struct.unpack_from(data)
        except struct.error:
            raise PdoLengthError(f"PDO 0x{self.can_id:03X} has {len(data)} bytes, "
                                 f"mapping needs {self.size}") from None

    def unpack_integers(self, data: bytes | bytearray) -> tuple[int, ...]:
        """`unpack` of a layout that maps integers only (ValueError at the call otherwise)."""
        if not self._integers_only:
            raise ValueError(f"PDO 0x{self.can_id:03X} maps a floating-point object")
        try:
            return self._struct.unpack_from(data)
        except struct.error:
            raise PdoLengthError(f"PDO 0x{self.can_id:03X} has {len(data)} bytes, "
                                 f"mapping needs {self.size}") from None


def layout_from_od_defaults(od: ObjectDictionary, comm_index: int) -> PdoLayout:
    """Layout of the PDO whose communication parameter is `comm_index` (0x1400.. RPDOs,
    0x1800.. TPDOs), as the dictionary configures it (DCF ParameterValue, else DefaultValue).
    """
    if not (RPDO_COMM_BASE <= comm_index < RPDO_MAPPING_BASE
            or TPDO_COMM_BASE <= comm_index < TPDO_MAPPING_BASE):
        raise ValueError(f"0x{comm_index:04X} is no PDO communication parameter")
    mapping_index = comm_index + MAPPING_OFFSET
    entries = []
    for sub in range(1, _configured(od, mapping_index, 0) + 1):
        index, mapped_sub, bits = split_mapping_entry(_configured(od, mapping_index, sub))
        var = find_variable(od, index, mapped_sub)
        if var is None:
            raise ValueError(f"0x{mapping_index:04X}:{sub:02X} maps 0x{index:04X}:"
                             f"{mapped_sub:02X}, which the dictionary lacks")
        if var.data_type is None:
            raise ValueError(f"0x{index:04X}:{mapped_sub:02X} has no data type")
        entries.append(PdoEntry(index, mapped_sub, bits, var.data_type))
    return PdoLayout(_configured(od, comm_index, 1), _configured(od, comm_index, 2),
                     tuple(entries))


def _configured(od: ObjectDictionary, index: int, sub: int) -> int:
    var = find_variable(od, index, sub)
    value = None if var is None else initial_value(var)
    if not isinstance(value, int):
        raise ValueError(f"dictionary has no integer value at 0x{index:04X}:{sub:02X}")
    return value
