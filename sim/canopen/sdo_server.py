"""CiA 301 SDO server of one virtual node: expedited and segmented upload and download."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from protocols import sdo
from protocols.sdo import SdoAbortCode, SdoKind
from sim.canopen.od_store import ObjectAccessError, ObjectStore


@dataclass(slots=True)
class _Transfer:
    """A segmented transfer in progress: download collects `data`, upload sends it."""

    download: bool
    index: int
    sub: int
    size: int | None
    data: bytearray
    toggle: bool = False
    offset: int = 0


class SdoServer:
    """Answers SDO requests (0x600+id) against an ObjectStore; `send(data)` sends 0x580+id."""

    def __init__(self, store: ObjectStore, send: Callable[[bytes], None]) -> None:
        self._store = store
        self._send = send
        self._transfer: _Transfer | None = None
        self._handlers = {
            SdoKind.INITIATE_DOWNLOAD_EXPEDITED: self._download_expedited,
            SdoKind.INITIATE_DOWNLOAD_SEGMENTED: self._download_initiate,
            SdoKind.DOWNLOAD_SEGMENT: self._download_segment,
            SdoKind.INITIATE_UPLOAD: self._upload_initiate,
            SdoKind.UPLOAD_SEGMENT_REQUEST: self._upload_segment,
        }

    def reset(self) -> None:
        """Forget any transfer in progress (NMT reset)."""
        self._transfer = None

    def handle(self, data: bytes) -> None:
        """Serve one request frame; frames that are not 8 bytes long are ignored."""
        try:
            frame = sdo.decode_sdo(data, is_request=True)
        except sdo.SdoFrameError:
            return
        if frame.kind is SdoKind.ABORT:
            self._transfer = None
            return
        handler = self._handlers.get(frame.kind)
        index, sub = frame.index, frame.sub
        if self._transfer is not None and frame.kind in (SdoKind.DOWNLOAD_SEGMENT,
                                                         SdoKind.UPLOAD_SEGMENT_REQUEST):
            index, sub = self._transfer.index, self._transfer.sub
        try:
            if handler is None:
                raise ObjectAccessError(SdoAbortCode.COMMAND_SPECIFIER, frame.kind.value)
            self._send(handler(frame))
        except ObjectAccessError as abort:
            self._transfer = None
            self._send(sdo.encode_abort(index, sub, abort.code))

    def _download_expedited(self, frame: sdo.SdoFrame) -> bytes:
        self._transfer = None
        self._store.download(frame.index, frame.sub, frame.payload, frame.size is not None)
        return sdo.encode_download_response(frame.index, frame.sub)

    def _download_initiate(self, frame: sdo.SdoFrame) -> bytes:
        self._transfer = None
        entry = self._store.entry(frame.index, frame.sub)
        if not entry.writable:
            raise ObjectAccessError(SdoAbortCode.WRITE_OF_READ_ONLY)
        if frame.size is not None and entry.size is not None and frame.size != entry.size:
            raise ObjectAccessError(SdoAbortCode.LENGTH_TOO_HIGH if frame.size > entry.size
                                else SdoAbortCode.LENGTH_TOO_LOW)
        self._transfer = _Transfer(True, frame.index, frame.sub, frame.size, bytearray())
        return sdo.encode_download_response(frame.index, frame.sub)

    def _segment_transfer(self, frame: sdo.SdoFrame, download: bool) -> _Transfer:
        transfer = self._transfer
        if transfer is None or transfer.download != download:
            raise ObjectAccessError(SdoAbortCode.COMMAND_SPECIFIER, "no transfer in progress")
        if frame.toggle != transfer.toggle:
            raise ObjectAccessError(SdoAbortCode.TOGGLE_BIT)
        transfer.toggle = not transfer.toggle
        return transfer

    def _download_segment(self, frame: sdo.SdoFrame) -> bytes:
        transfer = self._segment_transfer(frame, download=True)
        transfer.data += frame.payload
        if transfer.size is not None and len(transfer.data) > transfer.size:
            raise ObjectAccessError(SdoAbortCode.LENGTH_TOO_HIGH)
        if frame.last:
            self._transfer = None
            if transfer.size is not None and len(transfer.data) != transfer.size:
                raise ObjectAccessError(SdoAbortCode.LENGTH_MISMATCH)
            self._store.download(transfer.index, transfer.sub, bytes(transfer.data))
        return sdo.encode_download_segment_response(frame.toggle)

    def _upload_initiate(self, frame: sdo.SdoFrame) -> bytes:
        self._transfer = None
        data = self._store.upload(frame.index, frame.sub)
        if 1 <= len(data) <= sdo.EXPEDITED_MAX:
            return sdo.encode_upload_response_expedited(frame.index, frame.sub, data)
        self._transfer = _Transfer(False, frame.index, frame.sub, len(data), bytearray(data))
        return sdo.encode_upload_response_segmented(frame.index, frame.sub, len(data))

    def _upload_segment(self, frame: sdo.SdoFrame) -> bytes:
        transfer = self._segment_transfer(frame, download=False)
        start = transfer.offset
        chunk = bytes(transfer.data[start:start + sdo.SEGMENT_SIZE])
        transfer.offset = start + len(chunk)
        last = transfer.offset >= len(transfer.data)
        if last:
            self._transfer = None
        return sdo.encode_upload_segment_response(frame.toggle, chunk, last)
