"""SDO frame codecs, both directions."""

import pytest
from hypothesis import given
from hypothesis import strategies as st

from protocols.sdo import (
    SEGMENT_SIZE,
    SdoAbortCode,
    SdoFrame,
    SdoFrameError,
    SdoKind,
    abort_description,
    decode_sdo,
    encode_abort,
    encode_download_response,
    encode_download_segment,
    encode_download_segment_response,
    encode_initiate_download,
    encode_initiate_upload,
    encode_upload_response_expedited,
    encode_upload_response_segmented,
    encode_upload_segment_request,
    encode_upload_segment_response,
)

indices = st.integers(0, 0xFFFF)
subs = st.integers(0, 0xFF)


def request(data: bytes) -> SdoFrame:
    return decode_sdo(data, is_request=True)


def response(data: bytes) -> SdoFrame:
    return decode_sdo(data, is_request=False)


@pytest.mark.parametrize(
    ("frame", "expected"),
    [  # byte strings as a CANopen bus analyser shows them
        (encode_initiate_download(0x6040, 0, b"\x06\x00"), "2b40600006000000"),
        (encode_initiate_download(0x6060, 0, b"\x0a"), "2f6060000a000000"),
        (encode_initiate_download(0x607A, 0, b"\x10\x27\x00\x00"), "237a600010270000"),
        (encode_initiate_download(0x1008, 0, b"12345678"), "2108100008000000"),
        (encode_download_segment(False, b"1234567", False), "0031323334353637"),
        (encode_download_segment(True, b"8", True), "1d38000000000000"),
        (encode_initiate_upload(0x6041, 0), "4041600000000000"),
        (encode_upload_segment_request(True), "7000000000000000"),
        (encode_abort(0x6071, 0, SdoAbortCode.OBJECT_DOES_NOT_EXIST), "8071600000000206"),
        (encode_download_response(0x6040, 0), "6040600000000000"),
        (encode_download_segment_response(True), "3000000000000000"),
        (encode_upload_response_expedited(0x6041, 0, b"\x37\x02"), "4b41600037020000"),
        (encode_upload_response_expedited(0x1000, 0, b"\x92\x01\x02\x00"), "4300100092010200"),
        (encode_upload_response_segmented(0x1008, 0, 5), "4108100005000000"),
        (encode_upload_segment_response(False, b"EPOS4", True), "0545504f53340000"),
    ],
)
def test_wire_format(frame: bytes, expected: str) -> None:
    assert frame.hex() == expected


def test_every_frame_is_8_bytes() -> None:
    assert len(encode_download_segment(False, b"", True)) == 8
    with pytest.raises(SdoFrameError, match="8 bytes, got 7"):
        request(bytes(7))


def test_expedited_download_decodes_with_size() -> None:
    frame = request(encode_initiate_download(0x6071, 0, b"\xe8\x03"))
    assert frame == SdoFrame(SdoKind.INITIATE_DOWNLOAD_EXPEDITED, 0x6071, 0,
                             payload=b"\xe8\x03", size=2)


def test_expedited_without_size_carries_four_bytes() -> None:
    frame = request(bytes.fromhex("2240600006000000"))
    assert frame.kind is SdoKind.INITIATE_DOWNLOAD_EXPEDITED
    assert frame.payload == b"\x06\x00\x00\x00" and frame.size is None


def test_segmented_initiate_without_size() -> None:
    frame = response(bytes.fromhex("4008100000000000"))
    assert frame.kind is SdoKind.UPLOAD_RESPONSE_SEGMENTED and frame.size is None


def test_empty_download_goes_segmented() -> None:
    frame = request(encode_initiate_download(0x1008, 0, b""))
    assert frame.kind is SdoKind.INITIATE_DOWNLOAD_SEGMENTED and frame.size == 0


def test_direction_decides_the_meaning_of_a_command_specifier() -> None:
    frame = encode_download_response(0x6040, 0)  # scs 3 = ccs 3 upload segment request
    assert response(frame).kind is SdoKind.DOWNLOAD_RESPONSE
    assert request(frame).kind is SdoKind.UPLOAD_SEGMENT_REQUEST


@pytest.mark.parametrize("is_request", [True, False])
@pytest.mark.parametrize("command", [0xA0, 0xC0, 0xE0])  # block transfers and reserved
def test_block_transfer_is_unsupported(is_request: bool, command: int) -> None:
    data = bytes([command, 0x40, 0x60, 0x00, 0, 0, 0, 0])
    frame = decode_sdo(data, is_request=is_request)
    assert (frame.kind, frame.index, frame.sub) == (SdoKind.UNSUPPORTED, 0x6040, 0)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: encode_upload_response_expedited(0x6041, 0, b""), "1..4 bytes"),
        (lambda: encode_upload_response_expedited(0x6041, 0, b"12345"), "1..4 bytes"),
        (lambda: encode_download_segment(False, b"12345678", True), "at most 7"),
        (lambda: encode_initiate_upload(0x10000, 0), "address"),
        (lambda: encode_initiate_upload(0x1000, 256), "address"),
        (lambda: encode_upload_response_segmented(0x1008, 0, 2**32), "UNSIGNED32"),
    ],
)
def test_invalid_arguments_are_refused(call, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        call()


@given(indices, subs, st.binary(min_size=1, max_size=4))
def test_expedited_round_trip(index: int, sub: int, data: bytes) -> None:
    down = request(encode_initiate_download(index, sub, data))
    assert (down.kind, down.index, down.sub, down.payload, down.size) == (
        SdoKind.INITIATE_DOWNLOAD_EXPEDITED, index, sub, data, len(data))
    up = response(encode_upload_response_expedited(index, sub, data))
    assert (up.kind, up.index, up.sub, up.payload, up.size) == (
        SdoKind.UPLOAD_RESPONSE_EXPEDITED, index, sub, data, len(data))


@given(indices, subs)
def test_addressed_round_trip(index: int, sub: int) -> None:
    assert request(encode_initiate_upload(index, sub)) == SdoFrame(
        SdoKind.INITIATE_UPLOAD, index, sub)
    assert response(encode_download_response(index, sub)) == SdoFrame(
        SdoKind.DOWNLOAD_RESPONSE, index, sub)


@given(indices, subs, st.sampled_from(list(SdoAbortCode)), st.booleans())
def test_abort_round_trip(index: int, sub: int, code: SdoAbortCode, is_request: bool) -> None:
    frame = decode_sdo(encode_abort(index, sub, code), is_request=is_request)
    assert frame == SdoFrame(SdoKind.ABORT, index, sub, abort_code=code)


@given(st.booleans(), st.binary(max_size=SEGMENT_SIZE), st.booleans())
def test_segment_round_trip(toggle: bool, chunk: bytes, last: bool) -> None:
    down = request(encode_download_segment(toggle, chunk, last))
    assert down == SdoFrame(SdoKind.DOWNLOAD_SEGMENT, payload=chunk, toggle=toggle, last=last)
    up = response(encode_upload_segment_response(toggle, chunk, last))
    assert up == SdoFrame(SdoKind.UPLOAD_SEGMENT_RESPONSE, payload=chunk, toggle=toggle,
                          last=last)


@given(st.booleans())
def test_toggle_only_round_trip(toggle: bool) -> None:
    assert request(encode_upload_segment_request(toggle)) == SdoFrame(
        SdoKind.UPLOAD_SEGMENT_REQUEST, toggle=toggle)
    assert response(encode_download_segment_response(toggle)) == SdoFrame(
        SdoKind.DOWNLOAD_SEGMENT_RESPONSE, toggle=toggle)


@given(indices, subs, st.binary(min_size=5, max_size=100))
def test_segmented_download_reassembles(index: int, sub: int, data: bytes) -> None:
    initiate = request(encode_initiate_download(index, sub, data))
    assert initiate.kind is SdoKind.INITIATE_DOWNLOAD_SEGMENTED
    assert (initiate.index, initiate.sub, initiate.size) == (index, sub, len(data))
    received, toggle = b"", False
    for start in range(0, len(data), SEGMENT_SIZE):
        chunk = data[start:start + SEGMENT_SIZE]
        segment = request(encode_download_segment(toggle, chunk, start + SEGMENT_SIZE >= len(data)))
        assert segment.toggle is toggle
        received += segment.payload
        toggle = not toggle
    assert segment.last and received == data


def test_every_abort_code_has_a_description() -> None:
    assert all(abort_description(code) for code in SdoAbortCode)
    assert abort_description(0x06020000) == "object does not exist"
    assert abort_description(0x05030000) == "toggle bit not alternated"
    assert abort_description(0x0F00FFC0) == "unknown abort code 0x0F00FFC0"


def test_abort_codes_of_the_spec() -> None:
    assert SdoAbortCode.TOGGLE_BIT == 0x05030000
    assert SdoAbortCode.TIMEOUT == 0x05040000
    assert SdoAbortCode.WRITE_OF_READ_ONLY == 0x06010002
    assert SdoAbortCode.PDO_LENGTH_EXCEEDED == 0x06040042
    assert SdoAbortCode.VALUE_TOO_LOW == 0x06090032
    assert SdoAbortCode.DEVICE_STATE == 0x08000022
