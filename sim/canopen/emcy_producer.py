"""EMCY producer of a virtual node: the frame, 0x1001 error register, 0x1003 history, 0x603F."""

from __future__ import annotations

from collections.abc import Callable

from protocols import cobid, emcy
from protocols.sdo import SdoAbortCode
from sim.canopen.od_store import ObjectStore, SdoAbortError, Value

_ERROR_REGISTER = 0x1001
_HISTORY = 0x1003
_COB_ID_EMCY = 0x1014
_ERROR_CODE = 0x603F  # CiA 402 drives only
_COB_ID_INVALID = 1 << 31


class EmcyProducer:
    """Signals errors: EMCY frame, error register, newest-first history and 0x603F.

    Frames go out only while `enabled` (pre-operational and operational, per CiA 301).
    Writing 0 to 0x1003:00 clears the history; any other value is refused (0x06090030).
    """

    def __init__(self, store: ObjectStore, node_id: int,
                 send: Callable[[int, bytes], None]) -> None:
        self.enabled = False
        self._store = store
        self._node_id = node_id
        self._send = send
        self._history_size = 0
        while store.has(_HISTORY, self._history_size + 1):
            self._history_size += 1
        if self._history_size:
            store.on_write(_HISTORY, 0, self._history_count_written)

    def _cob_id(self) -> int | None:
        if not self._store.has(_COB_ID_EMCY):
            return cobid.emcy_cob_id(self._node_id)
        value = self._store.get(_COB_ID_EMCY)
        return None if value & _COB_ID_INVALID else value & 0x7FF

    def signal(self, error_code: int, vendor: bytes = b"") -> None:
        """Record and send error `error_code` (EPOS4 / CiA 301 code)."""
        store = self._store
        register = store.get(_ERROR_REGISTER) | emcy.error_register_for(error_code)
        store.set(_ERROR_REGISTER, 0, register)
        if store.has(_ERROR_CODE):
            store.set(_ERROR_CODE, 0, error_code)
        if self._history_size:
            count = store.get(_HISTORY, 0)
            for sub in range(min(count, self._history_size - 1), 0, -1):
                store.set(_HISTORY, sub + 1, store.get(_HISTORY, sub))
            store.set(_HISTORY, 1, error_code)
            store.set(_HISTORY, 0, min(count + 1, self._history_size))
        self._transmit(error_code, register, vendor)

    def clear(self) -> None:
        """All errors gone (fault reset): error register and 0x603F to 0, EMCY 0x0000 sent."""
        store = self._store
        store.set(_ERROR_REGISTER, 0, 0)
        if store.has(_ERROR_CODE):
            store.set(_ERROR_CODE, 0, emcy.NO_ERROR)
        self._transmit(emcy.NO_ERROR, 0, b"")

    def _transmit(self, error_code: int, register: int, vendor: bytes) -> None:
        cob_id = self._cob_id()
        if self.enabled and cob_id is not None:
            self._send(cob_id, emcy.encode_emcy(error_code, register, vendor))

    def _history_count_written(self, new: Value, _previous: Value) -> None:
        if new != 0:
            raise SdoAbortError(SdoAbortCode.VALUE_RANGE_EXCEEDED, "only 0 clears 0x1003")
        for sub in range(1, self._history_size + 1):
            self._store.set(_HISTORY, sub, 0)
