"""Blocking SDO client of one node over a MasterNetwork: expedited and segmented transfers.

Typed `read`/`write` take data types from the node's object dictionary and check existence,
access and the OD's value limits locally, so a request the device would abort is refused
with the same abort code before it reaches the bus.
"""

from __future__ import annotations

from collections.abc import Callable

from canopen.objectdictionary import ObjectDictionary, ODVariable

from drivers.errors import BusTimeout, SdoAbortError
from drivers.network import MasterNetwork
from protocols.cobid import sdo_rx_cob_id, sdo_tx_cob_id
from protocols.datatypes import SIZES, Value, decode_value, encode_value
from protocols.od import find_variable
from protocols.sdo import (
    EXPEDITED_MAX,
    SEGMENT_SIZE,
    SdoAbortCode,
    SdoFrame,
    SdoFrameError,
    SdoKind,
    decode_sdo,
    encode_abort,
    encode_download_segment,
    encode_initiate_download,
    encode_initiate_upload,
    encode_upload_segment_request,
)

DEFAULT_TIMEOUT_S = 0.5
"""Longest wait for one SDO response (s); CiA 301 leaves it to the application."""

_UPLOAD_INITIATED = (SdoKind.UPLOAD_RESPONSE_EXPEDITED, SdoKind.UPLOAD_RESPONSE_SEGMENTED)
_ADDRESSED_RESPONSES = (*_UPLOAD_INITIATED, SdoKind.DOWNLOAD_RESPONSE)  # carry index:sub


class SdoClient:
    """SDO client (one transfer at a time) of node `node_id` described by `od`."""

    def __init__(self, network: MasterNetwork, node_id: int, od: ObjectDictionary,
                 timeout_s: float = DEFAULT_TIMEOUT_S) -> None:
        self.network = network
        self.node_id = node_id
        self.od = od
        self.timeout_s = timeout_s
        self._request_cob_id = sdo_rx_cob_id(node_id)
        self._response: bytes | None = None
        self._waiting = False
        self._late_answer_expected = False
        self.on_unexpected: Callable[[bytes], None] | None = None
        """Called with an SDO response nobody asked for (one answer after a timeout is
        taken as late, not as unexpected)."""
        network.subscribe(sdo_tx_cob_id(node_id), self._on_response)

    # --- typed access through the object dictionary -----------------------------------------
    def read(self, index: int, sub: int = 0) -> Value:
        """Read index:sub, decoded with the data type of the OD."""
        var = self.variable(index, sub)
        if not var.readable:
            raise self._refused(index, sub, SdoAbortCode.READ_OF_WRITE_ONLY, "write-only")
        data_type = self._data_type(var, index, sub)
        data = self.upload(index, sub)
        size = SIZES.get(data_type)
        if size is not None and len(data) > size:  # expedited response without a size
            data = data[:size]
        return decode_value(data_type, data)

    def write(self, index: int, sub: int, value: Value) -> None:
        """Write `value` to index:sub, encoded with the data type of the OD."""
        var = self.variable(index, sub)
        if not var.writable:
            raise self._refused(index, sub, SdoAbortCode.WRITE_OF_READ_ONLY,
                                f"access {var.access_type}")
        data_type = self._data_type(var, index, sub)
        if isinstance(value, int | float):  # the OD's limits bound numbers only
            if var.max is not None and value > var.max:
                raise self._refused(index, sub, SdoAbortCode.VALUE_TOO_HIGH,
                                    f"{value} above the OD maximum {var.max}")
            if var.min is not None and value < var.min:
                raise self._refused(index, sub, SdoAbortCode.VALUE_TOO_LOW,
                                    f"{value} below the OD minimum {var.min}")
        try:
            data = encode_value(data_type, value)
        except ValueError as exc:
            raise self._refused(index, sub, SdoAbortCode.VALUE_RANGE_EXCEEDED, str(exc)) from None
        self.download(index, sub, data)

    def variable(self, index: int, sub: int = 0) -> ODVariable:
        """The OD entry of index:sub; refuses (SdoAbortError) when the node does not have it."""
        var = find_variable(self.od, index, sub)
        if var is None:
            code = (SdoAbortCode.SUB_INDEX_DOES_NOT_EXIST if index in self.od
                    else SdoAbortCode.OBJECT_DOES_NOT_EXIST)
            raise self._refused(index, sub, code, "not in the node's object dictionary")
        return var

    def data_type(self, index: int, sub: int = 0) -> int:
        """The CiA 301 data type of index:sub in the node's OD (refused when it has none)."""
        return self._data_type(self.variable(index, sub), index, sub)

    def _data_type(self, var: ODVariable, index: int, sub: int) -> int:
        """The CiA 301 data type of `var`; refuses an entry the OD gives none."""
        if var.data_type is None:
            raise self._refused(index, sub, SdoAbortCode.GENERAL_ERROR,
                                "no data type in the node's object dictionary")
        return int(var.data_type)

    def _refused(self, index: int, sub: int, code: int, reason: str) -> SdoAbortError:
        return SdoAbortError(self.node_id, index, sub, code, f"{reason}, not sent")

    # --- raw transfers ----------------------------------------------------------------------
    def upload(self, index: int, sub: int) -> bytes:
        """Read the raw bytes of index:sub (expedited or segmented)."""
        frame = self._exchange(index, sub, encode_initiate_upload(index, sub), _UPLOAD_INITIATED)
        if frame.kind is SdoKind.UPLOAD_RESPONSE_EXPEDITED:
            return frame.payload
        chunks: list[bytes] = []
        toggle = False
        while True:
            segment = self._exchange(index, sub, encode_upload_segment_request(toggle),
                                     (SdoKind.UPLOAD_SEGMENT_RESPONSE,))
            self._check_toggle(index, sub, segment, toggle)
            chunks.append(segment.payload)
            if segment.last:
                break
            toggle = not toggle
        data = b"".join(chunks)
        if frame.size is not None and len(data) != frame.size:
            raise self._abort(index, sub, SdoAbortCode.LENGTH_MISMATCH,
                              f"{len(data)} bytes received, {frame.size} announced")
        return data

    def download(self, index: int, sub: int, data: bytes) -> None:
        """Write raw bytes to index:sub (expedited up to 4 bytes, else segmented)."""
        self._exchange(index, sub, encode_initiate_download(index, sub, data),
                       (SdoKind.DOWNLOAD_RESPONSE,))
        if 0 < len(data) <= EXPEDITED_MAX:
            return
        toggle = False
        for start in range(0, max(len(data), 1), SEGMENT_SIZE):
            chunk = data[start:start + SEGMENT_SIZE]
            last = start + SEGMENT_SIZE >= len(data)
            segment = self._exchange(index, sub, encode_download_segment(toggle, chunk, last),
                                     (SdoKind.DOWNLOAD_SEGMENT_RESPONSE,))
            self._check_toggle(index, sub, segment, toggle)
            toggle = not toggle

    def _exchange(self, index: int, sub: int, request: bytes,
                  expected: tuple[SdoKind, ...]) -> SdoFrame:
        """Send one request and return the response of an expected kind."""
        self._response = None
        self._waiting = True
        try:
            self.network.send(self._request_cob_id, request)
            self.network.wait_until(self._answered, self.timeout_s,
                                    f"node {self.node_id} to answer SDO at 0x{index:04X}:{sub:02X} "
                                    f"(abort 0x{SdoAbortCode.TIMEOUT:08X} sent)")
        except BusTimeout:
            self._late_answer_expected = True
            self._send_abort(index, sub, SdoAbortCode.TIMEOUT)
            raise
        finally:
            self._waiting = False
        response = self._response
        if response is None:  # wait_until returns only once _answered() holds
            raise self._abort(index, sub, SdoAbortCode.GENERAL_ERROR, "no response")
        try:
            frame = decode_sdo(response, is_request=False)
        except SdoFrameError as exc:
            raise self._abort(index, sub, SdoAbortCode.GENERAL_ERROR, str(exc)) from None
        if frame.kind is SdoKind.ABORT:
            raise SdoAbortError(self.node_id, index, sub,
                                SdoAbortCode.GENERAL_ERROR if frame.abort_code is None
                                else frame.abort_code)
        if frame.kind not in expected:
            raise self._abort(index, sub, SdoAbortCode.COMMAND_SPECIFIER,
                              f"got {frame.kind.value}, expected {expected[0].value}")
        if frame.kind in _ADDRESSED_RESPONSES and (
                frame.index, frame.sub) != (index, sub):
            raise self._abort(index, sub, SdoAbortCode.GENERAL_ERROR,
                              f"response for 0x{frame.index:04X}:{frame.sub:02X}")
        return frame

    def _check_toggle(self, index: int, sub: int, segment: SdoFrame, toggle: bool) -> None:
        if segment.toggle != toggle:
            raise self._abort(index, sub, SdoAbortCode.TOGGLE_BIT, "segment toggle bit repeated")

    def _abort(self, index: int, sub: int, code: int, reason: str) -> SdoAbortError:
        """Abort the transfer on the bus; returns the error to raise."""
        self._send_abort(index, sub, code)
        return SdoAbortError(self.node_id, index, sub, code, reason)

    def _send_abort(self, index: int, sub: int, code: int) -> None:
        self.network.send(self._request_cob_id, encode_abort(index, sub, code))

    def _answered(self) -> bool:
        return self._response is not None

    def _on_response(self, data: bytes | bytearray, _timestamp_s: float) -> None:
        if self._waiting:
            self._response = bytes(data)
        elif self._late_answer_expected:
            self._late_answer_expected = False
        elif self.on_unexpected is not None:
            self.on_unexpected(bytes(data))
