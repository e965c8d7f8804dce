"""CiA 301 basic data types: codes, sizes, little-endian encoding and value ranges."""

import math
import operator
import struct
from typing import SupportsIndex

BOOLEAN = 0x01
INTEGER8 = 0x02
INTEGER16 = 0x03
INTEGER32 = 0x04
UNSIGNED8 = 0x05
UNSIGNED16 = 0x06
UNSIGNED32 = 0x07
REAL32 = 0x08
VISIBLE_STRING = 0x09
OCTET_STRING = 0x0A
UNICODE_STRING = 0x0B
DOMAIN = 0x0F
INTEGER24 = 0x10
REAL64 = 0x11
INTEGER40 = 0x12
INTEGER48 = 0x13
INTEGER56 = 0x14
INTEGER64 = 0x15
UNSIGNED24 = 0x16
UNSIGNED40 = 0x18
UNSIGNED48 = 0x19
UNSIGNED56 = 0x1A
UNSIGNED64 = 0x1B

# Built from the constants above, so keep it right below them.
NAMES: dict[int, str] = {
    code: name for name, code in globals().items() if name.isupper() and isinstance(code, int)
}
"""Data type code -> CiA 301 name, e.g. 0x07 -> "UNSIGNED32"."""

STRUCT_CODES: dict[int, str] = {
    BOOLEAN: "?", INTEGER8: "b", INTEGER16: "h", INTEGER32: "i", INTEGER64: "q",
    UNSIGNED8: "B", UNSIGNED16: "H", UNSIGNED32: "I", UNSIGNED64: "Q",
    REAL32: "f", REAL64: "d",
}
"""struct format characters (use with "<") of the types that have one."""

SIGNED_TYPES = frozenset({INTEGER8, INTEGER16, INTEGER24, INTEGER32, INTEGER40, INTEGER48,
                          INTEGER56, INTEGER64})
UNSIGNED_TYPES = frozenset({UNSIGNED8, UNSIGNED16, UNSIGNED24, UNSIGNED32, UNSIGNED40,
                            UNSIGNED48, UNSIGNED56, UNSIGNED64})
INTEGER_TYPES = SIGNED_TYPES | UNSIGNED_TYPES
FLOAT_TYPES = frozenset({REAL32, REAL64})
STRING_TYPES = frozenset({VISIBLE_STRING, OCTET_STRING, UNICODE_STRING, DOMAIN})

SIZES: dict[int, int] = {
    BOOLEAN: 1, INTEGER8: 1, UNSIGNED8: 1, INTEGER16: 2, UNSIGNED16: 2,
    INTEGER24: 3, UNSIGNED24: 3, INTEGER32: 4, UNSIGNED32: 4, REAL32: 4,
    INTEGER40: 5, UNSIGNED40: 5, INTEGER48: 6, UNSIGNED48: 6, INTEGER56: 7, UNSIGNED56: 7,
    INTEGER64: 8, UNSIGNED64: 8, REAL64: 8,
}
"""Size in bytes of every fixed-size type."""

_STRUCTS = {code: struct.Struct("<" + fmt) for code, fmt in STRUCT_CODES.items()}

Value = int | float | str | bytes


def type_name(data_type: int) -> str:
    """CiA 301 name of a data type code, or its hex code when unknown."""
    return NAMES.get(data_type, f"0x{data_type:04X}")


def integer_range(data_type: int) -> tuple[int, int]:
    """Inclusive (min, max) of an integer type (BOOLEAN counts as 0..1)."""
    if data_type in SIGNED_TYPES:
        half = 1 << (8 * SIZES[data_type] - 1)
        return -half, half - 1
    if data_type in UNSIGNED_TYPES:
        return 0, (1 << (8 * SIZES[data_type])) - 1
    if data_type == BOOLEAN:
        return 0, 1
    raise ValueError(f"{type_name(data_type)} is not an integer type")


def value_range(data_type: int) -> tuple[int | float, int | float]:
    """Inclusive (min, max) of a numeric type; floats give the finite range of the format."""
    if data_type in SIGNED_TYPES or data_type in UNSIGNED_TYPES or data_type == BOOLEAN:
        return integer_range(data_type)
    if data_type == REAL32:
        largest = struct.unpack("<f", b"\xff\xff\x7f\x7f")[0]
        return -largest, largest
    if data_type == REAL64:
        return -math.inf, math.inf
    raise ValueError(f"data type {type_name(data_type)} has no numeric range")


def encode_value(data_type: int, value: Value) -> bytes:
    """Little-endian wire bytes of `value`; ValueError when it does not fit the type."""
    if data_type in STRING_TYPES:
        return _encode_string(data_type, value)
    if data_type in INTEGER_TYPES or data_type == BOOLEAN:
        value = _checked_integer(data_type, value)
        if data_type not in _STRUCTS:
            return value.to_bytes(SIZES[data_type], "little", signed=data_type in SIGNED_TYPES)
    try:
        return _STRUCTS[data_type].pack(value)
    except KeyError:
        raise ValueError(f"cannot encode data type {type_name(data_type)}") from None
    except (struct.error, OverflowError) as exc:
        raise ValueError(f"{value!r} does not fit {type_name(data_type)}: {exc}") from None


def _checked_integer(data_type: int, value: Value) -> int:
    if not isinstance(value, SupportsIndex):
        raise ValueError(f"{type_name(data_type)} needs an integer, got {value!r}")
    number = operator.index(value)
    low, high = value_range(data_type)
    if not low <= number <= high:
        raise ValueError(f"{number} outside {type_name(data_type)} range [{low}, {high}]")
    return number


def decode_value(data_type: int, data: bytes) -> Value:
    """Value of little-endian wire bytes; ValueError when the length does not fit the type."""
    if data_type in STRING_TYPES:
        return _decode_string(data_type, data)
    size = SIZES.get(data_type)
    if size is None:
        raise ValueError(f"cannot decode data type {type_name(data_type)}")
    if len(data) != size:
        raise ValueError(f"{type_name(data_type)} needs {size} bytes, got {len(data)}")
    if data_type in _STRUCTS:
        return _STRUCTS[data_type].unpack(data)[0]
    return int.from_bytes(data, "little", signed=data_type in SIGNED_TYPES)


def _encode_string(data_type: int, value: Value) -> bytes:
    if data_type == VISIBLE_STRING and isinstance(value, str):
        return value.encode("ascii")
    if data_type == UNICODE_STRING and isinstance(value, str):
        return value.encode("utf-16-le")
    if isinstance(value, bytes | bytearray):
        return bytes(value)
    needed = "str" if data_type in (VISIBLE_STRING, UNICODE_STRING) else "bytes"
    raise ValueError(f"{type_name(data_type)} needs {needed}, got {type(value).__name__}")


def _decode_string(data_type: int, data: bytes) -> Value:
    if data_type == VISIBLE_STRING:
        return data.decode("ascii").rstrip("\x00")
    if data_type == UNICODE_STRING:
        return data.decode("utf-16-le").rstrip("\x00")
    return bytes(data)

