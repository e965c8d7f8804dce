"""EMCY frames and EPOS4 error names."""

import pytest
from hypothesis import given
from hypothesis import strategies as st

from protocols.emcy import (
    EPOS4_ERROR_NAMES,
    Emcy,
    ErrorRegister,
    decode_emcy,
    encode_emcy,
    error_name,
    error_register_for,
)


def test_wire_format() -> None:
    frame = encode_emcy(0x8611, ErrorRegister.GENERIC | ErrorRegister.MOTION, b"\x01\x02")
    assert frame.hex() == "1186810102000000"
    assert decode_emcy(frame) == Emcy(0x8611, 0x81, b"\x01\x02\x00\x00\x00")
    assert decode_emcy(frame).name == "Following error"


@given(st.integers(0, 0xFFFF), st.integers(0, 0xFF), st.binary(max_size=5))
def test_round_trip(code: int, register: int, vendor: bytes) -> None:
    emcy = decode_emcy(encode_emcy(code, register, vendor))
    assert emcy == Emcy(code, register, vendor.ljust(5, b"\x00"))


def test_malformed_frames_are_refused() -> None:
    with pytest.raises(ValueError, match="8 bytes"):
        decode_emcy(bytes(3))
    with pytest.raises(ValueError, match="5 bytes"):
        encode_emcy(0x1000, 1, bytes(6))
    with pytest.raises(ValueError, match="too wide"):
        encode_emcy(0x10000, 1)


@pytest.mark.parametrize(
    ("code", "name"),
    [
        (0x0000, "No error"),
        (0x2310, "Overcurrent error"),
        (0x3210, "Overvoltage error"),
        (0x8130, "CAN heartbeat error"),
        (0x8611, "Following error"),
        (0x8A82, "Software position limit error"),
        (0x1085, "Generic initialization error"),
        (0x5482, "Hardware error"),
        (0x61A0, "Internal software error"),
        (0x1234, "unknown error 0x1234"),
    ],
)
def test_error_names(code: int, name: str) -> None:
    assert error_name(code) == name


def test_names_of_the_spec_are_present() -> None:
    spec_codes = [0x0000, 0x1000, 0x2310, 0x3210, 0x3220, 0x4210, 0x5113, 0x6320, 0x7320,
                  0x8110, 0x8111, 0x8120, 0x8130, 0x8150, 0x81FD, 0x81FE, 0x81FF, 0x8210,
                  0x8250, 0x8611, 0x8A80, 0x8A82, 0xFF02]
    assert all(code in EPOS4_ERROR_NAMES for code in spec_codes)


@pytest.mark.parametrize(
    ("code", "register"),
    [
        (0x0000, 0x00),
        (0x1000, 0x01),
        (0x2310, 0x03),
        (0x3220, 0x05),
        (0x5113, 0x05),
        (0x4210, 0x09),
        (0x7320, 0x21),
        (0x8130, 0x11),
        (0x8611, 0x81),
        (0x8A82, 0x81),
        (0x8A88, 0x01),
    ],
)
def test_error_register_for(code: int, register: int) -> None:
    assert error_register_for(code) == register
