"""PDO mapping entries and precompiled layouts."""

import dataclasses

import pytest
from hypothesis import given
from hypothesis import strategies as st

from protocols import datatypes as dt
from protocols.od import EPOS4_EDS_PATH, load_od
from protocols.pdo import (
    COB_ID_INVALID,
    COB_ID_NO_RTR,
    PdoEntry,
    PdoLayout,
    PdoLengthError,
    is_synchronous,
    layout_from_od_defaults,
    mapping_entry,
    split_mapping_entry,
)

TPDO1 = PdoLayout(0x181 | COB_ID_NO_RTR, 1, ((0x6041, 0, 16, dt.UNSIGNED16),
                                             (0x6064, 0, 32, dt.INTEGER32)))
MAPPABLE = [dt.BOOLEAN, dt.INTEGER8, dt.INTEGER16, dt.INTEGER32, dt.INTEGER64, dt.UNSIGNED8,
            dt.UNSIGNED16, dt.UNSIGNED32, dt.UNSIGNED64, dt.REAL32, dt.REAL64]


def test_mapping_entry_wire_value() -> None:
    assert mapping_entry(0x6041, 0, 16) == 0x60410010
    assert split_mapping_entry(0x30D30120) == (0x30D3, 1, 32)
    with pytest.raises(ValueError, match="mapping entry"):
        mapping_entry(0x6041, 0, 65)


@given(st.integers(0, 0xFFFF), st.integers(0, 0xFF), st.integers(1, 64))
def test_mapping_entry_round_trip(index: int, sub: int, bits: int) -> None:
    assert split_mapping_entry(mapping_entry(index, sub, bits)) == (index, sub, bits)


def test_layout_packs_little_endian() -> None:
    assert TPDO1.pack((0x0237, -2)) == b"\x37\x02\xfe\xff\xff\xff"
    assert TPDO1.unpack(b"\x37\x02\xfe\xff\xff\xff") == (0x0237, -2)
    assert (TPDO1.size, TPDO1.can_id, TPDO1.valid) == (6, 0x181, True)
    assert TPDO1.mapping_entries() == (0x60410010, 0x60640020)
    assert all(isinstance(e, PdoEntry) for e in TPDO1.entries)


def test_invalid_bit_and_replace() -> None:
    disabled = dataclasses.replace(TPDO1, cob_id=TPDO1.cob_id | COB_ID_INVALID)
    assert not disabled.valid and disabled.can_id == 0x181
    assert disabled.pack((1, 2)) == TPDO1.pack((1, 2))


def test_empty_layout() -> None:
    empty = PdoLayout(0x481, 1, ())
    assert empty.pack(()) == b"" and empty.unpack(b"") == ()


@pytest.mark.parametrize(
    ("entries", "message"),
    [
        (((0x6064, 0, 24, dt.INTEGER24),), "24 bits of INTEGER24"),
        (((0x6064, 0, 16, dt.INTEGER32),), "16 bits of INTEGER32"),
        (((0x1008, 0, 32, dt.VISIBLE_STRING),), "VISIBLE_STRING"),
        (((0x6064, 0, 32, dt.INTEGER32),) * 3, "96 bits, over 64"),
    ],
)
def test_unmappable_layouts_are_refused(entries: tuple, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        PdoLayout(0x181, 1, entries)


def test_values_that_do_not_fit_are_refused() -> None:
    with pytest.raises(ValueError, match="PDO 0x181"):
        TPDO1.pack((0x10000, 0))
    with pytest.raises(ValueError, match="PDO 0x181"):
        TPDO1.pack((1,))


def test_short_frame_is_a_length_error_and_long_frame_is_accepted() -> None:
    with pytest.raises(PdoLengthError, match="5 bytes, mapping needs 6"):
        TPDO1.unpack(bytes(5))
    assert TPDO1.unpack(b"\x37\x02\x01\x00\x00\x00\xff\xff") == (0x0237, 1)


@st.composite
def layouts_and_values(draw: st.DrawFn) -> tuple[PdoLayout, tuple]:
    types = draw(st.lists(st.sampled_from(MAPPABLE), max_size=8).filter(
        lambda ts: sum(dt.SIZES[t] for t in ts) <= 8))
    entries = tuple((0x2000 + i, 0, 8 * dt.SIZES[t], t) for i, t in enumerate(types))
    values = []
    for t in types:
        if t in dt.FLOAT_TYPES:
            values.append(draw(st.floats(width=32 if t == dt.REAL32 else 64, allow_nan=False)))
        elif t == dt.BOOLEAN:
            values.append(draw(st.booleans()))
        else:
            low, high = dt.value_range(t)
            values.append(draw(st.integers(int(low), int(high))))
    return PdoLayout(0x281, 254, entries), tuple(values)


@given(layouts_and_values())
def test_pack_unpack_round_trip(case: tuple[PdoLayout, tuple]) -> None:
    layout, values = case
    data = layout.pack(values)
    assert len(data) == layout.size
    assert layout.unpack(data) == values
    pairs = zip(layout.entries, values, strict=True)
    assert data == b"".join(dt.encode_value(entry.data_type, v) for entry, v in pairs)


def test_transmission_types() -> None:
    assert is_synchronous(0) and is_synchronous(1) and is_synchronous(240)
    assert not is_synchronous(254) and not is_synchronous(255)


def test_bench_default_layouts_from_the_eds() -> None:
    od = load_od(EPOS4_EDS_PATH, 2)
    expected = {
        0x1800: (0x40000182, [(0x6041, 16), (0x6064, 32)]),
        0x1801: (0x40000282, [(0x606C, 32), (0x6077, 16)]),
        0x1400: (0x202, [(0x6040, 16), (0x6071, 16)]),
        0x1401: (0x302, [(0x607A, 32)]),
        0x1402: (0x402, [(0x60FF, 32)]),
    }
    for comm_index, (cob_id, mapped) in expected.items():
        layout = layout_from_od_defaults(od, comm_index)
        assert layout.cob_id == cob_id and layout.transmission_type == 1
        assert [(e.index, e.bits) for e in layout.entries] == mapped
    assert not layout_from_od_defaults(od, 0x1802).valid


def test_layout_from_od_refuses_other_indices() -> None:
    with pytest.raises(ValueError, match="0x1600 is no PDO communication parameter"):
        layout_from_od_defaults(load_od(EPOS4_EDS_PATH, 2), 0x1600)
