"""EMCY producer of a virtual node: the frame, 0x1001 error register, 0x1003 history, 0x603F."""

from __future__ import annotations

from collections.abc import Callable

from protocols import cobid, emcy
from protocols.objects import COB_ID_EMCY, ERROR_CODE, ERROR_REGISTER, PRE_DEFINED_ERROR_FIELD
from protocols.sdo import SdoAbortCode
from sim.canopen.od_store import ObjectAccessError, ObjectStore, Value

_COB_ID_INVALID = 1 << 31
_COB_ID_MASK = 0x7FF


class EmcyProducer:
    """Signals errors: EMCY frame, error register, newest-first history and 0x603F.

    Frames go out only while `enabled` (pre-operational and operational, per CiA 301).
    Writing 0 to 0x1003:00 clears the history; any other value is refused (0x06090030).
    0x603F (error code) exists on CiA 402 drives only and is kept where the dictionary has it.
    """

    def __init__(self, store: ObjectStore, node_id: int,
                 send: Callable[[int, bytes], None]) -> None:
        self.enabled = False
        self._store = store
        self._node_id = node_id
        self._send = send
        self._history_size = 0
        while store.has(PRE_DEFINED_ERROR_FIELD, self._history_size + 1):
            self._history_size += 1
        if self._history_size:
            store.on_write(PRE_DEFINED_ERROR_FIELD, 0, self._history_count_written)

    def _cob_id(self) -> int | None:
        if not self._store.has(COB_ID_EMCY):
            return cobid.emcy_cob_id(self._node_id)
        value = self._store.integer(COB_ID_EMCY)
        return None if value & _COB_ID_INVALID else value & _COB_ID_MASK

    def signal(self, error_code: int, vendor: bytes = b"") -> None:
        """Record and send error `error_code` (EPOS4 / CiA 301 code)."""
        store = self._store
        register = store.integer(ERROR_REGISTER) | emcy.error_register_for(error_code)
        store.set(ERROR_REGISTER, 0, register)
        if store.has(ERROR_CODE):
            store.set(ERROR_CODE, 0, error_code)
        if self._history_size:
            count = store.integer(PRE_DEFINED_ERROR_FIELD, 0)
            for sub in range(min(count, self._history_size - 1), 0, -1):
                store.set(PRE_DEFINED_ERROR_FIELD, sub + 1, store.get(PRE_DEFINED_ERROR_FIELD, sub))
            store.set(PRE_DEFINED_ERROR_FIELD, 1, error_code)
            store.set(PRE_DEFINED_ERROR_FIELD, 0, min(count + 1, self._history_size))
        self._transmit(error_code, register, vendor)

    def clear(self) -> None:
        """All errors gone (fault reset): error register and 0x603F to 0, EMCY 0x0000 sent."""
        store = self._store
        store.set(ERROR_REGISTER, 0, 0)
        if store.has(ERROR_CODE):
            store.set(ERROR_CODE, 0, emcy.NO_ERROR)
        self._transmit(emcy.NO_ERROR, 0, b"")

    def _transmit(self, error_code: int, register: int, vendor: bytes) -> None:
        cob_id = self._cob_id()
        if self.enabled and cob_id is not None:
            self._send(cob_id, emcy.encode_emcy(error_code, register, vendor))

    def _history_count_written(self, new: Value, _previous: Value) -> None:
        if new != 0:
            raise ObjectAccessError(SdoAbortCode.VALUE_RANGE_EXCEEDED, "only 0 clears 0x1003")
        for sub in range(1, self._history_size + 1):
            self._store.set(PRE_DEFINED_ERROR_FIELD, sub, 0)
