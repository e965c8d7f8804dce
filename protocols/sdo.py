"""CiA 301 SDO frames: expedited and segmented upload/download, client and server side.

Every SDO frame is 8 bytes. Byte 0 holds the command specifier (bits 7..5) and its flags;
initiate and abort frames carry index (little-endian) and sub-index in bytes 1..3. Block
transfer is not implemented: its frames decode as UNSUPPORTED so a server can abort them.
"""

import struct
from dataclasses import dataclass
from enum import Enum, IntEnum

FRAME_SIZE = 8
EXPEDITED_MAX = 4  # data bytes in an expedited transfer
SEGMENT_SIZE = 7  # data bytes in one segment


class SdoAbortCode(IntEnum):
    """CiA 301 SDO abort codes."""

    TOGGLE_BIT = 0x05030000
    TIMEOUT = 0x05040000
    COMMAND_SPECIFIER = 0x05040001
    INVALID_BLOCK_SIZE = 0x05040002
    INVALID_SEQUENCE_NUMBER = 0x05040003
    CRC_ERROR = 0x05040004
    OUT_OF_MEMORY = 0x05040005
    UNSUPPORTED_ACCESS = 0x06010000
    READ_OF_WRITE_ONLY = 0x06010001
    WRITE_OF_READ_ONLY = 0x06010002
    OBJECT_DOES_NOT_EXIST = 0x06020000
    CANNOT_BE_MAPPED = 0x06040041
    PDO_LENGTH_EXCEEDED = 0x06040042
    PARAMETER_INCOMPATIBILITY = 0x06040043
    INTERNAL_INCOMPATIBILITY = 0x06040047
    HARDWARE_ERROR = 0x06060000
    LENGTH_MISMATCH = 0x06070010
    LENGTH_TOO_HIGH = 0x06070012
    LENGTH_TOO_LOW = 0x06070013
    SUB_INDEX_DOES_NOT_EXIST = 0x06090011
    VALUE_RANGE_EXCEEDED = 0x06090030
    VALUE_TOO_HIGH = 0x06090031
    VALUE_TOO_LOW = 0x06090032
    MAX_LESS_THAN_MIN = 0x06090036
    RESOURCE_NOT_AVAILABLE = 0x060A0023
    GENERAL_ERROR = 0x08000000
    CANNOT_STORE = 0x08000020
    LOCAL_CONTROL = 0x08000021
    DEVICE_STATE = 0x08000022
    NO_OBJECT_DICTIONARY = 0x08000023
    NO_DATA = 0x08000024


_DESCRIPTIONS: dict[int, str] = {
    SdoAbortCode.TOGGLE_BIT: "toggle bit not alternated",
    SdoAbortCode.TIMEOUT: "SDO protocol timed out",
    SdoAbortCode.COMMAND_SPECIFIER: "command specifier not valid or unknown",
    SdoAbortCode.INVALID_BLOCK_SIZE: "invalid block size",
    SdoAbortCode.INVALID_SEQUENCE_NUMBER: "invalid sequence number",
    SdoAbortCode.CRC_ERROR: "CRC error",
    SdoAbortCode.OUT_OF_MEMORY: "out of memory",
    SdoAbortCode.UNSUPPORTED_ACCESS: "unsupported access to an object",
    SdoAbortCode.READ_OF_WRITE_ONLY: "attempt to read a write-only object",
    SdoAbortCode.WRITE_OF_READ_ONLY: "attempt to write a read-only object",
    SdoAbortCode.OBJECT_DOES_NOT_EXIST: "object does not exist",
    SdoAbortCode.CANNOT_BE_MAPPED: "object cannot be mapped to the PDO",
    SdoAbortCode.PDO_LENGTH_EXCEEDED: "mapped objects would exceed the PDO length",
    SdoAbortCode.PARAMETER_INCOMPATIBILITY: "general parameter incompatibility",
    SdoAbortCode.INTERNAL_INCOMPATIBILITY: "general internal incompatibility in the device",
    SdoAbortCode.HARDWARE_ERROR: "access failed due to a hardware error",
    SdoAbortCode.LENGTH_MISMATCH: "data type does not match, length of service parameter "
    "does not match",
    SdoAbortCode.LENGTH_TOO_HIGH: "data type does not match, length of service parameter "
    "too high",
    SdoAbortCode.LENGTH_TOO_LOW: "data type does not match, length of service parameter "
    "too low",
    SdoAbortCode.SUB_INDEX_DOES_NOT_EXIST: "sub-index does not exist",
    SdoAbortCode.VALUE_RANGE_EXCEEDED: "value range of parameter exceeded",
    SdoAbortCode.VALUE_TOO_HIGH: "value of parameter written too high",
    SdoAbortCode.VALUE_TOO_LOW: "value of parameter written too low",
    SdoAbortCode.MAX_LESS_THAN_MIN: "maximum value is less than minimum value",
    SdoAbortCode.RESOURCE_NOT_AVAILABLE: "resource not available: SDO connection",
    SdoAbortCode.GENERAL_ERROR: "general error",
    SdoAbortCode.CANNOT_STORE: "data cannot be transferred or stored to the application",
    SdoAbortCode.LOCAL_CONTROL: "data cannot be transferred or stored because of local "
    "control",
    SdoAbortCode.DEVICE_STATE: "data cannot be transferred or stored in the present "
    "device state",
    SdoAbortCode.NO_OBJECT_DICTIONARY: "no object dictionary present",
    SdoAbortCode.NO_DATA: "no data available",
}


def abort_description(code: int) -> str:
    """Short CiA 301 description of an abort code, e.g. "object does not exist"."""
    return _DESCRIPTIONS.get(code, f"unknown abort code 0x{code:08X}")


class SdoKind(Enum):
    """What an SDO frame is; the names follow the encoder that builds the frame."""

    # client -> server (requests)
    INITIATE_DOWNLOAD_EXPEDITED = "initiate download expedited"
    INITIATE_DOWNLOAD_SEGMENTED = "initiate download segmented"
    DOWNLOAD_SEGMENT = "download segment"
    INITIATE_UPLOAD = "initiate upload"
    UPLOAD_SEGMENT_REQUEST = "upload segment request"
    # server -> client (responses)
    DOWNLOAD_RESPONSE = "download response"
    DOWNLOAD_SEGMENT_RESPONSE = "download segment response"
    UPLOAD_RESPONSE_EXPEDITED = "upload response expedited"
    UPLOAD_RESPONSE_SEGMENTED = "upload response segmented"
    UPLOAD_SEGMENT_RESPONSE = "upload segment response"
    # either direction
    ABORT = "abort"
    UNSUPPORTED = "unsupported"  # block transfer or a reserved command specifier


@dataclass(frozen=True, slots=True)
class SdoFrame:
    """A decoded SDO frame. Fields a frame kind does not carry keep their defaults.

    index/sub: object address (initiate, response and abort frames; 0 in segment frames).
    payload: data bytes carried (expedited data or segment data, without padding).
    toggle/last: segment toggle bit and "no more segments" flag.
    size: bytes of the whole transfer when the frame indicates it, else None.
    abort_code: the abort code of an ABORT frame, else None.
    """

    kind: SdoKind
    index: int = 0
    sub: int = 0
    payload: bytes = b""
    toggle: bool = False
    last: bool = False
    size: int | None = None
    abort_code: int | None = None


class SdoFrameError(ValueError):
    """A frame that cannot be an SDO frame (wrong length)."""


# Command specifiers (byte 0, bits 7..5) per direction.
_CCS_DOWNLOAD_SEGMENT = 0
_CCS_INITIATE_DOWNLOAD = 1
_CCS_INITIATE_UPLOAD = 2
_CCS_UPLOAD_SEGMENT = 3
_SCS_UPLOAD_SEGMENT = 0
_SCS_DOWNLOAD_SEGMENT = 1
_SCS_INITIATE_UPLOAD = 2
_SCS_INITIATE_DOWNLOAD = 3
_CS_ABORT = 4

_ADDRESSED = struct.Struct("<BHB4s")  # command, index, sub, 4 data bytes (zero padded)
_SEGMENT = struct.Struct("<B7s")  # command, 7 data bytes (zero padded)
_U32 = struct.Struct("<I")
_TOGGLE = 0x10
_EXPEDITED = 0x02
_SIZE_INDICATED = 0x01
_LAST = 0x01


def _addressed(command: int, index: int, sub: int, data: bytes = b"") -> bytes:
    if not (0 <= index <= 0xFFFF and 0 <= sub <= 0xFF):
        raise ValueError(f"SDO address 0x{index:X}:{sub:X} outside 0..0xFFFF:0..0xFF")
    return _ADDRESSED.pack(command, index, sub, data)


def _size_bytes(size: int) -> bytes:
    if not 0 <= size <= 0xFFFFFFFF:
        raise ValueError(f"SDO transfer size {size} does not fit UNSIGNED32")
    return _U32.pack(size)


def _expedited(cs: int, index: int, sub: int, data: bytes) -> bytes:
    if not 1 <= len(data) <= EXPEDITED_MAX:
        raise ValueError(f"expedited SDO data must be 1..4 bytes, got {len(data)}")
    flags = ((EXPEDITED_MAX - len(data)) << 2) | _EXPEDITED | _SIZE_INDICATED
    return _addressed((cs << 5) | flags, index, sub, data)


def _segment(cs: int, toggle: bool, chunk: bytes, last: bool) -> bytes:
    if len(chunk) > SEGMENT_SIZE:
        raise ValueError(f"SDO segment holds at most 7 bytes, got {len(chunk)}")
    flags = (_TOGGLE if toggle else 0) | ((SEGMENT_SIZE - len(chunk)) << 1) | (_LAST if last else 0)
    return _SEGMENT.pack((cs << 5) | flags, chunk)


def _toggle_only(cs: int, toggle: bool) -> bytes:
    return _SEGMENT.pack((cs << 5) | (_TOGGLE if toggle else 0), b"")


# client side


def encode_initiate_download(index: int, sub: int, data: bytes) -> bytes:
    """Start writing `data` to index:sub: expedited for 1..4 bytes, else segmented with size."""
    if 1 <= len(data) <= EXPEDITED_MAX:
        return _expedited(_CCS_INITIATE_DOWNLOAD, index, sub, data)
    command = (_CCS_INITIATE_DOWNLOAD << 5) | _SIZE_INDICATED
    return _addressed(command, index, sub, _size_bytes(len(data)))


def encode_download_segment(toggle: bool, chunk: bytes, last: bool) -> bytes:
    """One segment (0..7 bytes) of a segmented download; `last` marks the final one."""
    return _segment(_CCS_DOWNLOAD_SEGMENT, toggle, chunk, last)


def encode_initiate_upload(index: int, sub: int) -> bytes:
    """Request to read index:sub."""
    return _addressed(_CCS_INITIATE_UPLOAD << 5, index, sub)


def encode_upload_segment_request(toggle: bool) -> bytes:
    """Request the next segment of a segmented upload."""
    return _toggle_only(_CCS_UPLOAD_SEGMENT, toggle)


def encode_abort(index: int, sub: int, code: int) -> bytes:
    """Abort the transfer at index:sub with a CiA 301 abort code (either direction)."""
    return _addressed(_CS_ABORT << 5, index, sub, _size_bytes(code))


# server side


def encode_download_response(index: int, sub: int) -> bytes:
    """Confirm an initiate download (expedited or segmented) of index:sub."""
    return _addressed(_SCS_INITIATE_DOWNLOAD << 5, index, sub)


def encode_download_segment_response(toggle: bool) -> bytes:
    """Confirm a download segment, echoing its toggle bit."""
    return _toggle_only(_SCS_DOWNLOAD_SEGMENT, toggle)


def encode_upload_response_expedited(index: int, sub: int, data: bytes) -> bytes:
    """Answer an upload of index:sub with 1..4 data bytes."""
    return _expedited(_SCS_INITIATE_UPLOAD, index, sub, data)


def encode_upload_response_segmented(index: int, sub: int, size: int) -> bytes:
    """Answer an upload of index:sub announcing a segmented transfer of `size` bytes."""
    command = (_SCS_INITIATE_UPLOAD << 5) | _SIZE_INDICATED
    return _addressed(command, index, sub, _size_bytes(size))


def encode_upload_segment_response(toggle: bool, chunk: bytes, last: bool) -> bytes:
    """One segment (0..7 bytes) of a segmented upload; `last` marks the final one."""
    return _segment(_SCS_UPLOAD_SEGMENT, toggle, chunk, last)


# decoding


def _decode_segment(kind: SdoKind, data: bytes) -> SdoFrame:
    command = data[0]
    unused = (command >> 1) & 0x07
    return SdoFrame(kind, payload=bytes(data[1:FRAME_SIZE - unused]),
                    toggle=bool(command & _TOGGLE), last=bool(command & _LAST))


def _decode_toggle(kind: SdoKind, data: bytes) -> SdoFrame:
    return SdoFrame(kind, toggle=bool(data[0] & _TOGGLE))


def _decode_address(kind: SdoKind, data: bytes) -> SdoFrame:
    _, index, sub, _ = _ADDRESSED.unpack(data)
    return SdoFrame(kind, index, sub)


def _decode_abort(kind: SdoKind, data: bytes) -> SdoFrame:
    _, index, sub, code = _ADDRESSED.unpack(data)
    return SdoFrame(kind, index, sub, abort_code=_U32.unpack(code)[0])


def _decode_initiate(expedited: SdoKind, segmented: SdoKind, data: bytes) -> SdoFrame:
    command, index, sub, tail = _ADDRESSED.unpack(data)
    size_indicated = bool(command & _SIZE_INDICATED)
    if command & _EXPEDITED:
        payload = tail[:EXPEDITED_MAX - ((command >> 2) & 0x03)] if size_indicated else tail
        return SdoFrame(expedited, index, sub, payload=payload,
                        size=len(payload) if size_indicated else None)
    size = _U32.unpack(tail)[0] if size_indicated else None
    return SdoFrame(segmented, index, sub, size=size)


def _download_initiate(data: bytes) -> SdoFrame:
    return _decode_initiate(SdoKind.INITIATE_DOWNLOAD_EXPEDITED,
                            SdoKind.INITIATE_DOWNLOAD_SEGMENTED, data)


def _upload_initiate(data: bytes) -> SdoFrame:
    return _decode_initiate(SdoKind.UPLOAD_RESPONSE_EXPEDITED,
                            SdoKind.UPLOAD_RESPONSE_SEGMENTED, data)


_REQUESTS = {
    _CCS_DOWNLOAD_SEGMENT: lambda d: _decode_segment(SdoKind.DOWNLOAD_SEGMENT, d),
    _CCS_INITIATE_DOWNLOAD: _download_initiate,
    _CCS_INITIATE_UPLOAD: lambda d: _decode_address(SdoKind.INITIATE_UPLOAD, d),
    _CCS_UPLOAD_SEGMENT: lambda d: _decode_toggle(SdoKind.UPLOAD_SEGMENT_REQUEST, d),
    _CS_ABORT: lambda d: _decode_abort(SdoKind.ABORT, d),
}
_RESPONSES = {
    _SCS_UPLOAD_SEGMENT: lambda d: _decode_segment(SdoKind.UPLOAD_SEGMENT_RESPONSE, d),
    _SCS_DOWNLOAD_SEGMENT: lambda d: _decode_toggle(SdoKind.DOWNLOAD_SEGMENT_RESPONSE, d),
    _SCS_INITIATE_UPLOAD: _upload_initiate,
    _SCS_INITIATE_DOWNLOAD: lambda d: _decode_address(SdoKind.DOWNLOAD_RESPONSE, d),
    _CS_ABORT: lambda d: _decode_abort(SdoKind.ABORT, d),
}


def decode_sdo(data: bytes, *, is_request: bool) -> SdoFrame:
    """Classify an SDO frame. `is_request`: True for client -> server (COB-ID 0x600+id),
    False for server -> client (0x580+id); the command specifiers overlap between the two.
    """
    if len(data) != FRAME_SIZE:
        raise SdoFrameError(f"SDO frame must be 8 bytes, got {len(data)}")
    decoders = _REQUESTS if is_request else _RESPONSES
    decoder = decoders.get(data[0] >> 5)
    if decoder is None:
        _, index, sub, _ = _ADDRESSED.unpack(data)
        return SdoFrame(SdoKind.UNSUPPORTED, index, sub, payload=bytes(data))
    return decoder(data)
