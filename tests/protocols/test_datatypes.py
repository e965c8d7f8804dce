"""CiA 301 data types: encoding, decoding, ranges."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from protocols import datatypes as dt

INTEGER_TYPES = sorted(dt.INTEGER_TYPES)


def test_codes_match_cia301() -> None:
    assert (dt.BOOLEAN, dt.INTEGER8, dt.INTEGER16, dt.INTEGER32) == (1, 2, 3, 4)
    assert (dt.UNSIGNED8, dt.UNSIGNED16, dt.UNSIGNED32, dt.REAL32) == (5, 6, 7, 8)
    assert (dt.VISIBLE_STRING, dt.INTEGER64, dt.UNSIGNED64) == (9, 0x15, 0x1B)
    assert dt.type_name(dt.UNSIGNED32) == "UNSIGNED32"
    assert dt.type_name(0x99) == "0x0099"


@pytest.mark.parametrize(
    ("data_type", "expected"),
    [
        (dt.INTEGER8, (-128, 127)),
        (dt.UNSIGNED16, (0, 65535)),
        (dt.INTEGER24, (-(2**23), 2**23 - 1)),
        (dt.INTEGER32, (-(2**31), 2**31 - 1)),
        (dt.UNSIGNED64, (0, 2**64 - 1)),
        (dt.BOOLEAN, (0, 1)),
    ],
)
def test_value_range(data_type: int, expected: tuple[int, int]) -> None:
    assert dt.value_range(data_type) == expected


def test_value_range_of_reals_and_strings() -> None:
    low, high = dt.value_range(dt.REAL32)
    assert low == -high and math.isclose(high, 3.4028234663852886e38)
    with pytest.raises(ValueError, match="VISIBLE_STRING"):
        dt.value_range(dt.VISIBLE_STRING)


def test_wire_bytes_are_little_endian() -> None:
    assert dt.encode_value(dt.UNSIGNED16, 0x1234) == b"\x34\x12"
    assert dt.encode_value(dt.INTEGER32, -2) == b"\xfe\xff\xff\xff"
    assert dt.encode_value(dt.INTEGER24, -2) == b"\xfe\xff\xff"
    assert dt.encode_value(dt.REAL32, 1.0) == b"\x00\x00\x80\x3f"
    assert dt.decode_value(dt.UNSIGNED48, b"\x01\x00\x00\x00\x00\x80") == 0x800000000001


@pytest.mark.parametrize("data_type", INTEGER_TYPES)
def test_integer_round_trip_at_the_limits(data_type: int) -> None:
    for value in dt.value_range(data_type):
        data = dt.encode_value(data_type, value)
        assert len(data) == dt.SIZES[data_type]
        assert dt.decode_value(data_type, data) == value


@given(st.sampled_from(INTEGER_TYPES), st.data())
def test_integer_round_trip(data_type: int, data: st.DataObject) -> None:
    low, high = dt.value_range(data_type)
    value = data.draw(st.integers(int(low), int(high)))
    assert dt.decode_value(data_type, dt.encode_value(data_type, value)) == value


@given(st.floats(width=32, allow_nan=False))
def test_real32_round_trip(value: float) -> None:
    assert dt.decode_value(dt.REAL32, dt.encode_value(dt.REAL32, value)) == value


@given(st.text(alphabet=st.characters(min_codepoint=1, max_codepoint=127)))
def test_visible_string_round_trip(text: str) -> None:
    assert dt.decode_value(dt.VISIBLE_STRING, dt.encode_value(dt.VISIBLE_STRING, text)) == text


def test_strings_and_domains() -> None:
    assert dt.decode_value(dt.VISIBLE_STRING, b"EPOS4\x00") == "EPOS4"
    assert dt.encode_value(dt.UNICODE_STRING, "ab") == b"a\x00b\x00"
    assert dt.decode_value(dt.DOMAIN, b"\x01\x02") == b"\x01\x02"
    with pytest.raises(ValueError, match="needs bytes"):
        dt.encode_value(dt.OCTET_STRING, "text")


def test_boolean() -> None:
    assert dt.encode_value(dt.BOOLEAN, True) == b"\x01"
    assert dt.decode_value(dt.BOOLEAN, b"\x00") is False


@pytest.mark.parametrize(
    ("data_type", "value", "message"),
    [
        (dt.UNSIGNED8, 256, "outside UNSIGNED8"),
        (dt.UNSIGNED32, -1, "outside UNSIGNED32"),
        (dt.INTEGER24, 2**23, "outside INTEGER24"),
        (dt.INTEGER16, 1.5, "needs an integer"),
        (dt.REAL32, 1e39, "does not fit REAL32"),
        (0x20, 0, "cannot encode"),
    ],
)
def test_values_that_do_not_fit_are_refused(data_type: int, value: float, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        dt.encode_value(data_type, value)


def test_wrong_length_is_refused() -> None:
    with pytest.raises(ValueError, match="needs 4 bytes, got 2"):
        dt.decode_value(dt.INTEGER32, b"\x00\x00")
    with pytest.raises(ValueError, match="cannot decode"):
        dt.decode_value(0x20, b"")
