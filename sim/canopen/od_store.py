"""Slave-side object dictionary data store: values, access rights, limits and write hooks.

Built from a `canopen.ObjectDictionary` (an EDS or DCF parsed by protocols.od.load_od). Values
live in one flat list (`ObjectStore.values`) indexed by each entry's `slot`, so the hot path
(PDO packing, drive set-points) reads them without a dictionary lookup.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

import canopen

from protocols import datatypes as dt
from protocols.sdo import SdoAbortCode

Value = dt.Value
WriteHook = Callable[[Value, Value], None]
"""Called as hook(new, previous) after a bus write is stored; raise ObjectAccessError to
veto it."""

_READABLE = frozenset({"ro", "const", "rw", "rwr", "rww"})
_WRITABLE = frozenset({"wo", "rw", "rwr", "rww"})
_NODE_ID_MASK = 0x7F


class ObjectAccessError(Exception):
    """An access the object dictionary refuses (no such object, read-only, out of range,
    vetoed by a write hook); the SDO server answers it with abort `code`."""

    def __init__(self, code: SdoAbortCode, detail: str = "") -> None:
        super().__init__(f"SDO abort 0x{code:08X}" + (f": {detail}" if detail else ""))
        self.code = code


@dataclass(slots=True)
class Entry:
    """One sub-index: what it holds and who may access it. `size` is None for strings."""

    index: int
    sub: int
    name: str
    data_type: int
    access: str
    low: int | float | None
    high: int | float | None
    initial: Value
    slot: int
    pdo_mappable: bool
    size: int | None
    readable: bool
    writable: bool


def integer(value: Value) -> int:
    """`value` of an integer object; TypeError for any other kind of value."""
    if isinstance(value, int):
        return value
    raise TypeError(f"expected an integer object value, got {value!r}")


def _zero(data_type: int | None) -> Value:
    """Zero of a type (0 for an entry that declares none)."""
    if data_type in (dt.VISIBLE_STRING, dt.UNICODE_STRING):
        return ""
    if data_type in dt.STRING_TYPES:
        return b""
    return 0.0 if data_type in dt.FLOAT_TYPES else 0


def _initial_value(var: canopen.objectdictionary.ODVariable, node_id: int) -> Value:
    """Power-on value: the DCF's ParameterValue, else the EDS DefaultValue, else zero.

    A DCF stores node-relative values (COB-IDs) for the node it was written for; they are moved
    to `node_id`, as the device would recompute them from its own node-ID.
    """
    if var.value is not None:
        value = var.value
        if var.relative and "$NODEID" not in getattr(var, "value_raw", "").upper():
            value = (value & ~_NODE_ID_MASK) | node_id
        return value
    if var.default is not None:
        return var.default
    return _zero(var.data_type)


def _variables(od: canopen.ObjectDictionary) -> Iterator[canopen.objectdictionary.ODVariable]:
    for obj in od.indices.values():
        if isinstance(obj, canopen.objectdictionary.ODVariable):
            yield obj
        elif isinstance(obj, canopen.objectdictionary.ODArray) and 0 in obj.subindices:
            highest = obj.subindices[0].default or 0
            yield from (obj[sub] for sub in sorted(set(obj.subindices) | set(range(highest + 1))))
        else:
            yield from (obj.subindices[sub] for sub in sorted(obj.subindices))


class ObjectStore:
    """Values of every sub-index of a device's dictionary, with CiA 301 access checks."""

    def __init__(self, od: canopen.ObjectDictionary, node_id: int) -> None:
        self.values: list[Value] = []
        self._entries: dict[tuple[int, int], Entry] = {}
        self._indices: set[int] = set()
        self._hooks: dict[int, WriteHook] = {}
        for var in _variables(od):
            data_type = var.data_type if var.data_type is not None else dt.DOMAIN
            access = var.access_type.lower()
            initial = _initial_value(var, node_id)
            entry = Entry(var.index, var.subindex, var.name, data_type, access, var.min, var.max,
                          initial, len(self.values), bool(var.pdo_mappable),
                          dt.SIZES.get(data_type), access in _READABLE, access in _WRITABLE)
            self._entries[var.index, var.subindex] = entry
            self._indices.add(var.index)
            self.values.append(initial)

    def has(self, index: int, sub: int = 0) -> bool:
        """True when index:sub exists."""
        return (index, sub) in self._entries

    def entry(self, index: int, sub: int) -> Entry:
        """The entry at index:sub; ObjectAccessError (object / sub-index does not exist)
        otherwise."""
        try:
            return self._entries[index, sub]
        except KeyError:
            code = (SdoAbortCode.SUB_INDEX_DOES_NOT_EXIST if index in self._indices
                    else SdoAbortCode.OBJECT_DOES_NOT_EXIST)
            raise ObjectAccessError(code, f"0x{index:04X}:{sub:02X}") from None

    def get(self, index: int, sub: int = 0) -> Value:
        """Current value of index:sub (device units)."""
        return self.values[self.entry(index, sub).slot]

    def integer(self, index: int, sub: int = 0) -> int:
        """Current value of the integer object index:sub; TypeError for another type."""
        return integer(self.values[self.entry(index, sub).slot])

    def integer_at(self, slot: int) -> int:
        """Value at `slot` (an entry's slot) of an integer object; TypeError otherwise."""
        return integer(self.values[slot])

    def set(self, index: int, sub: int, value: Value) -> None:
        """Set a value from inside the device: no access check, no hooks."""
        self.values[self.entry(index, sub).slot] = value

    def commission(self, index: int, sub: int, value: Value) -> None:
        """Make `value` the stored power-on value of index:sub, as a DCF ParameterValue would;
        it is restored by every reset."""
        entry = self.entry(index, sub)
        entry.initial = value
        self.values[entry.slot] = value

    def on_write(self, index: int, sub: int, hook: WriteHook) -> None:
        """Call `hook(new, previous)` after every bus write of index:sub (SDO or RPDO)."""
        slot = self.entry(index, sub).slot
        if slot in self._hooks:
            raise ValueError(f"0x{index:04X}:{sub:02X} already has a write hook")
        self._hooks[slot] = hook

    def write(self, entry: Entry, value: Value) -> None:
        """Store a value written over the bus and run its hook; a vetoing hook restores it."""
        values, slot = self.values, entry.slot
        previous = values[slot]
        values[slot] = value
        hook = self._hooks.get(slot)
        if hook is not None:
            try:
                hook(value, previous)
            except ObjectAccessError:
                values[slot] = previous
                raise

    def upload(self, index: int, sub: int) -> bytes:
        """Wire bytes of index:sub for an SDO upload (checks read access)."""
        entry = self.entry(index, sub)
        if not entry.readable:
            raise ObjectAccessError(SdoAbortCode.READ_OF_WRITE_ONLY, f"0x{index:04X}:{sub:02X}")
        try:
            return dt.encode_value(entry.data_type, self.values[entry.slot])
        except ValueError as exc:
            raise ObjectAccessError(SdoAbortCode.GENERAL_ERROR, str(exc)) from None

    def download(self, index: int, sub: int, data: bytes, size_indicated: bool = True) -> None:
        """Write wire bytes from an SDO download: access, length and value range checked.

        Without an indicated size (expedited, 4 bytes) the data is cut to the type's size.
        """
        entry = self.entry(index, sub)
        if not entry.writable:
            raise ObjectAccessError(SdoAbortCode.WRITE_OF_READ_ONLY, f"0x{index:04X}:{sub:02X}")
        size = entry.size
        if size is not None and len(data) != size:
            if len(data) < size:
                raise ObjectAccessError(SdoAbortCode.LENGTH_TOO_LOW,
                                        f"{len(data)} of {size} bytes")
            if size_indicated:
                raise ObjectAccessError(SdoAbortCode.LENGTH_TOO_HIGH,
                                        f"{len(data)} of {size} bytes")
            data = data[:size]
        try:
            value = dt.decode_value(entry.data_type, data)
        except (ValueError, UnicodeDecodeError) as exc:
            raise ObjectAccessError(SdoAbortCode.LENGTH_MISMATCH, str(exc)) from None
        if isinstance(value, int | float):
            if entry.high is not None and value > entry.high:
                raise ObjectAccessError(SdoAbortCode.VALUE_TOO_HIGH, f"{value} > {entry.high}")
            if entry.low is not None and value < entry.low:
                raise ObjectAccessError(SdoAbortCode.VALUE_TOO_LOW, f"{value} < {entry.low}")
        self.write(entry, value)

    def reset(self, first_index: int, last_index: int) -> None:
        """Restore the power-on values of every entry in first_index..last_index (no hooks)."""
        for entry in self._entries.values():
            if first_index <= entry.index <= last_index:
                self.values[entry.slot] = entry.initial
