"""Slave-side PDO engine: TPDOs on SYNC or on change, RPDOs into the object store, remapping.

PDO parameters live in the store (0x1400.., 0x1600.., 0x1800.., 0x1A00..); write hooks check
every SDO write against the CiA 301 remapping procedure (invalidate the COB-ID, mapping count
0, entries, count, validate the COB-ID) and recompile the PDO at once.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from operator import itemgetter

from protocols import datatypes
from protocols import pdo as pdo_codec
from protocols.pdo import PdoEntry, PdoLayout, PdoLengthError
from protocols.sdo import SdoAbortCode
from sim.canopen.od_store import Entry, ObjectAccessError, ObjectStore, Value, integer

_PDO_LENGTH_ERROR = 0x8210  # EMCY: RPDO shorter than its mapping
_PDO_LENGTH_EXCEEDED = 0x8220  # EMCY: RPDO longer than its mapping
_COB_ID_EXTENDED = 1 << 29
_INHIBIT_NS = 100_000  # 0x18xx sub 3 counts 100 us
_EVENT_TIMER_NS = 1_000_000  # 0x18xx sub 5 counts ms
_MAX_PDOS = 0x200  # CiA 301: up to 512 RPDOs and 512 TPDOs per node
_TRANSMISSION_TYPES = frozenset(range(pdo_codec.TRANSMISSION_SYNC_MAX + 1)) | {
    pdo_codec.TRANSMISSION_EVENT_MANUFACTURER, pdo_codec.TRANSMISSION_EVENT_PROFILE}
"""Accepted by TPDOs and RPDOs alike; 241..253 (reserved, RTR-only) are refused."""


Picker = Callable[[list[Value]], Sequence[int | float]]
"""Picks the values a PDO maps out of the store's value list, in mapping order."""


def _no_values(_values: list[Value]) -> Sequence[int | float]:
    return ()


def _getter(slots: tuple[int, ...]) -> Picker:
    """The Picker of `slots`: operator.itemgetter, a C call (a one-slot slice for one).

    Mapped entries are numeric (`mapped_entry` admits only types with a struct code), so
    what it picks are ints and floats.
    """
    if not slots:
        return _no_values
    if len(slots) == 1:
        return itemgetter(slice(slots[0], slots[0] + 1))
    return itemgetter(*slots)


class _Pdo:
    """What RPDOs and TPDOs share: parameters, compiled layout, validity."""

    transmit: bool

    def __init__(self, store: ObjectStore, comm_index: int) -> None:
        self.store = store
        self.comm_index = comm_index
        self.map_index = comm_index + pdo_codec.MAPPING_OFFSET
        self.layout: PdoLayout | None = None
        self.slots: tuple[int, ...] = ()

    @property
    def valid(self) -> bool:
        """True when the COB-ID's bit 31 is clear."""
        return not self.store.integer(self.comm_index, 1) & pdo_codec.COB_ID_INVALID

    def mapped_entry(self, value: int) -> PdoEntry:
        """Check one mapping entry against the dictionary (CiA 301: 0x06040041 if unmappable)."""
        index, sub, bits = pdo_codec.split_mapping_entry(value)
        if not self.store.has(index, sub):
            raise ObjectAccessError(SdoAbortCode.CANNOT_BE_MAPPED,
                                    f"0x{index:04X}:{sub:02X} missing")
        entry = self.store.entry(index, sub)
        allowed = entry.readable if self.transmit else entry.writable
        size = datatypes.SIZES.get(entry.data_type)
        if not (entry.pdo_mappable and allowed and datatypes.STRUCT_CODES.get(entry.data_type)
                and size is not None and bits == 8 * size):
            raise ObjectAccessError(SdoAbortCode.CANNOT_BE_MAPPED,
                                f"0x{index:04X}:{sub:02X} with {bits} bits")
        return PdoEntry(index, sub, bits, entry.data_type)

    def mapping(self, count: int) -> tuple[PdoEntry, ...]:
        """The first `count` mapping entries, checked, and within 64 bits."""
        entries = tuple(self.mapped_entry(self.store.integer(self.map_index, sub))
                        for sub in range(1, count + 1))
        if sum(e.bits for e in entries) > pdo_codec.MAX_BITS:
            raise ObjectAccessError(SdoAbortCode.PDO_LENGTH_EXCEEDED)
        return entries

    def compile(self) -> None:
        """Rebuild layout and slots from the stored parameters; None unless valid and mapped."""
        if not self.valid:
            self.layout, self.slots = None, ()
            return
        store = self.store
        entries = self.mapping(store.integer(self.map_index, 0))
        if not entries:
            self.layout, self.slots = None, ()
            return
        self.layout = PdoLayout(store.integer(self.comm_index, 1),
                                store.integer(self.comm_index, 2), entries)
        self.slots = tuple(store.entry(e.index, e.sub).slot for e in entries)


class TransmitPdo(_Pdo):
    """One TPDO: every n-th SYNC (types 1..240), at SYNC on change (0), on change (254/255)."""

    transmit = True

    def __init__(self, store: ObjectStore, comm_index: int) -> None:
        super().__init__(store, comm_index)
        self.every_n_sync = 0
        self.event_driven = False
        self.inhibit_ns = 0
        self.event_timer_ns = 0
        self.counter = 0
        self.last_data: bytes | None = None
        self.last_sent_ns = 0
        self.pick = _getter(())

    def compile(self) -> None:
        super().compile()
        store, comm = self.store, self.comm_index
        kind = store.integer(comm, 2)
        self.every_n_sync = kind if self.layout is not None and 1 <= kind <= 240 else 0
        self.event_driven = self.layout is not None and kind >= 254
        self.inhibit_ns = store.integer(comm, 3) * _INHIBIT_NS if store.has(comm, 3) else 0
        self.event_timer_ns = (store.integer(comm, 5) * _EVENT_TIMER_NS if store.has(comm, 5)
                               else 0)
        self.counter = 0
        self.last_data = None
        self.pick = _getter(self.slots)


class ReceivePdo(_Pdo):
    """One RPDO: synchronous (0..240) data waits for the next SYNC, 254/255 apply at once."""

    transmit = False

    def __init__(self, store: ObjectStore, comm_index: int,
                 emcy: Callable[[int], None]) -> None:
        super().__init__(store, comm_index)
        self.synchronous = False
        self.pending: bytes | None = None
        self._emcy = emcy
        self._entries: tuple[Entry, ...] = ()

    def compile(self) -> None:
        super().compile()
        self.synchronous = (self.layout is not None
                            and pdo_codec.is_synchronous(self.store.integer(self.comm_index, 2)))
        self.pending = None
        self._entries = tuple(self.store.entry(e.index, e.sub) for e in self.layout.entries) \
            if self.layout is not None else ()

    def apply(self, data: bytes) -> None:
        """Decode a frame into the store; a short frame is dropped with EMCY 0x8210, and so
        is any frame of an RPDO that is not valid and mapped."""
        layout = self.layout
        if layout is None:
            return
        try:
            values = layout.unpack(data)
        except PdoLengthError:
            self._emcy(_PDO_LENGTH_ERROR)
            return
        if len(data) > layout.size:
            self._emcy(_PDO_LENGTH_EXCEEDED)
        write = self.store.write
        for entry, value in zip(self._entries, values, strict=True):
            try:
                write(entry, value)
            except ObjectAccessError:
                continue


class PdoEngine:
    """Every PDO of one node. `send(can_id, data)` transmits; `routes_changed()` is called
    when the set of RPDO identifiers changes. PDOs run only while `operational` is True.
    """

    def __init__(self, store: ObjectStore, send: Callable[[int, bytes], None],
                 emcy: Callable[[int], None], routes_changed: Callable[[], None]) -> None:
        self.operational = False
        self._store = store
        self._send = send
        self._routes_changed = routes_changed
        self.tpdos = [TransmitPdo(store, pdo_codec.TPDO_COMM_BASE + i)
                      for i in range(_MAX_PDOS) if self._exists(pdo_codec.TPDO_COMM_BASE + i)]
        self.rpdos = [ReceivePdo(store, pdo_codec.RPDO_COMM_BASE + i, emcy)
                      for i in range(_MAX_PDOS) if self._exists(pdo_codec.RPDO_COMM_BASE + i)]
        self._sync_tpdos: tuple[TransmitPdo, ...] = ()
        self._event_tpdos: tuple[TransmitPdo, ...] = ()
        self._sync_rpdos: tuple[ReceivePdo, ...] = ()
        for p in (*self.tpdos, *self.rpdos):
            self._install_hooks(p)

    def _exists(self, comm_index: int) -> bool:
        store = self._store
        return (store.has(comm_index, 1) and store.has(comm_index, 2)
                and store.has(comm_index + pdo_codec.MAPPING_OFFSET, 0))

    def load(self) -> None:
        """Compile every PDO from the store (after boot or a communication reset)."""
        for p in (*self.tpdos, *self.rpdos):
            try:
                p.compile()
            except ObjectAccessError:
                p.layout, p.slots = None, ()
        self._refresh()

    def _refresh(self) -> None:
        self._sync_tpdos = tuple(p for p in self.tpdos if p.layout is not None
                                 and p.layout.transmission_type <= 240)
        self._event_tpdos = tuple(p for p in self.tpdos if p.event_driven)
        self._sync_rpdos = tuple(p for p in self.rpdos if p.synchronous)
        self._routes_changed()

    def routes(self) -> dict[int, Callable[[bytes], None]]:
        """CAN identifier -> frame handler of every valid RPDO."""
        return {p.layout.can_id: self._receiver(p) for p in self.rpdos if p.layout is not None}

    def _receiver(self, rpdo: ReceivePdo) -> Callable[[bytes], None]:
        def receive(data: bytes) -> None:
            self.receive(rpdo, data)
        return receive

    def receive(self, rpdo: ReceivePdo, data: bytes) -> None:
        """An RPDO frame arrived: buffer it until SYNC or apply it now."""
        if not self.operational:
            return
        if rpdo.synchronous:
            rpdo.pending = data
        else:
            rpdo.apply(data)

    def apply_sync_rpdos(self) -> None:
        """SYNC: apply the synchronous RPDO data received since the last SYNC."""
        if not self.operational:
            return
        for rpdo in self._sync_rpdos:
            data = rpdo.pending
            if data is not None:
                rpdo.pending = None
                rpdo.apply(data)

    def transmit_sync_tpdos(self, now_ns: int) -> None:
        """SYNC: send the synchronous TPDOs due now."""
        if not self.operational:
            return
        values, send = self._store.values, self._send
        for tpdo in self._sync_tpdos:
            n = tpdo.every_n_sync
            if n:
                tpdo.counter += 1
                if tpdo.counter < n:
                    continue
                tpdo.counter = 0
                layout = tpdo.layout
                if layout is not None:
                    send(layout.can_id, layout.pack(tpdo.pick(values)))
            else:
                self._send_if_changed(tpdo, values, now_ns)

    def transmit_events(self, now_ns: int) -> None:
        """Send the event-driven TPDOs whose data changed (after the inhibit time) or whose
        event timer expired."""
        if not self.operational:
            return
        values = self._store.values
        for tpdo in self._event_tpdos:
            if tpdo.last_data is not None and now_ns - tpdo.last_sent_ns < tpdo.inhibit_ns:
                continue
            timer = tpdo.event_timer_ns
            if timer and now_ns - tpdo.last_sent_ns >= timer:
                tpdo.last_data = None
            self._send_if_changed(tpdo, values, now_ns)

    def _send_if_changed(self, tpdo: TransmitPdo, values: list[Value], now_ns: int) -> None:
        layout = tpdo.layout
        if layout is None:
            return
        data = layout.pack(tpdo.pick(values))
        if data != tpdo.last_data:
            tpdo.last_data = data
            tpdo.last_sent_ns = now_ns
            self._send(layout.can_id, data)

    def restart(self) -> None:
        """Entering OPERATIONAL: cyclic counters restart and event TPDOs are sent afresh."""
        for tpdo in self.tpdos:
            tpdo.counter = 0
            tpdo.last_data = None
        for rpdo in self.rpdos:
            rpdo.pending = None

    def _install_hooks(self, p: _Pdo) -> None:
        store, comm, mapping = self._store, p.comm_index, p.map_index
        store.on_write(comm, 1, lambda new, old: self._cob_id_written(p, integer(new),
                                                                      integer(old)))
        store.on_write(comm, 2, lambda new, old: self._type_written(p, integer(new)))
        for sub in (3, 5):
            if store.has(comm, sub):
                store.on_write(comm, sub, lambda new, old: self._recompile(p))
        store.on_write(mapping, 0, lambda new, old: self._count_written(p, integer(new)))
        sub = 1
        while store.has(mapping, sub):
            store.on_write(mapping, sub, lambda new, old: self._entry_written(p, integer(new)))
            sub += 1

    def _recompile(self, p: _Pdo) -> None:
        p.compile()
        self._refresh()

    def _cob_id_written(self, p: _Pdo, new: int, old: int) -> None:
        if new & _COB_ID_EXTENDED:
            raise ObjectAccessError(SdoAbortCode.VALUE_RANGE_EXCEEDED,
                                    "29-bit COB-IDs unsupported")
        both_valid = not (new | old) & pdo_codec.COB_ID_INVALID
        if both_valid and (new ^ old) & pdo_codec.COB_ID_MASK:
            raise ObjectAccessError(SdoAbortCode.VALUE_RANGE_EXCEEDED,
                                    "COB-ID of a valid PDO cannot change")
        self._recompile(p)

    def _type_written(self, p: _Pdo, new: int) -> None:
        if new not in _TRANSMISSION_TYPES:
            raise ObjectAccessError(SdoAbortCode.VALUE_RANGE_EXCEEDED,
                                    f"transmission type {new}")
        self._recompile(p)

    def _check_remappable(self, p: _Pdo) -> None:
        if self.operational or p.valid:
            raise ObjectAccessError(SdoAbortCode.DEVICE_STATE,
                                    "remap only a PDO that is invalid, outside OPERATIONAL")

    def _count_written(self, p: _Pdo, count: int) -> None:
        self._check_remappable(p)
        if not self._store.has(p.map_index, count):
            raise ObjectAccessError(SdoAbortCode.VALUE_TOO_HIGH, f"{count} mapping entries")
        p.mapping(count)

    def _entry_written(self, p: _Pdo, value: int) -> None:
        self._check_remappable(p)
        if self._store.get(p.map_index, 0):
            raise ObjectAccessError(SdoAbortCode.DEVICE_STATE,
                                    "set the mapping count to 0 first")
        if value:
            p.mapped_entry(value)
