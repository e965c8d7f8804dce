"""Object dictionary helpers and the shipped EPOS4-style EDS."""

from collections.abc import Iterator
from pathlib import Path

import canopen
import pytest
from canopen.objectdictionary import ObjectDictionary, ODVariable

from protocols import datatypes as dt
from protocols.od import EPOS4_EDS_PATH, find_variable, has_object, initial_value, load_od
from protocols.pdo import layout_from_od_defaults

NODE_ID = 3

# DESIGN section 3 and the additions the drivers rely on: (index, sub-indices).
REQUIRED = {
    0x1000: [0], 0x1001: [0], 0x1003: [0, 1], 0x1006: [0], 0x1016: [0, 1], 0x1017: [0],
    0x1018: [0, 1, 2, 3, 4],
    **{0x1400 + n: [0, 1, 2] for n in range(4)},
    **{0x1600 + n: list(range(9)) for n in range(4)},
    **{0x1800 + n: [0, 1, 2] for n in range(4)},
    **{0x1A00 + n: list(range(9)) for n in range(4)},
    0x603F: [0], 0x6040: [0], 0x6041: [0], 0x6060: [0], 0x6061: [0], 0x6064: [0],
    0x6065: [0], 0x606C: [0], 0x6071: [0], 0x6072: [0], 0x6076: [0], 0x6077: [0],
    0x607A: [0], 0x607D: [0, 1, 2], 0x607F: [0], 0x6080: [0], 0x6081: [0], 0x6083: [0],
    0x6084: [0], 0x6085: [0], 0x6098: [0], 0x6099: [0, 1, 2], 0x609A: [0], 0x60B1: [0],
    0x60B2: [0], 0x60C2: [0, 1, 2], 0x60FF: [0], 0x6502: [0],
}


@pytest.fixture(scope="module")
def eds() -> ObjectDictionary:
    return load_od(EPOS4_EDS_PATH, NODE_ID)


@pytest.fixture
def reference(reference_dcf: Path) -> ObjectDictionary:
    return load_od(reference_dcf, 1)


def variables(od: ObjectDictionary) -> Iterator[ODVariable]:
    for obj in od.values():
        yield from [obj] if isinstance(obj, ODVariable) else obj.values()


def test_eds_loads_with_canopen() -> None:
    od = canopen.import_od(str(EPOS4_EDS_PATH), NODE_ID)
    assert od.device_information.vendor_number == 0xFB
    assert od.device_information.nr_of_RXPDO == od.device_information.nr_of_TXPDO == 4


@pytest.mark.parametrize(("index", "subs"), REQUIRED.items(), ids=lambda v: f"{v}")
def test_required_objects_are_present(eds: ObjectDictionary, index: int, subs: list[int]) -> None:
    missing = [sub for sub in subs if not has_object(eds, index, sub)]
    assert not missing, f"0x{index:04X} lacks sub-indices {missing}"


def test_objects_the_reference_lacks(eds: ObjectDictionary) -> None:
    cycle = find_variable(eds, 0x1006)
    assert (cycle.data_type, cycle.access_type) == (dt.UNSIGNED32, "rw")
    assert initial_value(cycle) == 1000  # us
    value, exponent = (initial_value(find_variable(eds, 0x60C2, sub)) for sub in (1, 2))
    assert find_variable(eds, 0x60C2, 1).data_type == dt.UNSIGNED8
    assert find_variable(eds, 0x60C2, 2).data_type == dt.INTEGER8
    assert value * 10.0**exponent == pytest.approx(initial_value(cycle) * 1e-6)
    assert find_variable(eds, 0x6072).data_type == dt.UNSIGNED16


def test_identity_error_history_and_modes(eds: ObjectDictionary) -> None:
    assert initial_value(find_variable(eds, 0x1018, 1)) == 0xFB
    history = [find_variable(eds, 0x1003, sub) for sub in range(6)]
    assert history[0].writable and not any(var.writable for var in history[1:])
    assert initial_value(find_variable(eds, 0x6502)) == 0x3A5


def test_node_id_expressions_are_resolved(eds: ObjectDictionary) -> None:
    assert initial_value(find_variable(eds, 0x1014)) == 0x80 + NODE_ID
    assert initial_value(find_variable(eds, 0x1200, 2)) == 0x580 + NODE_ID
    assert initial_value(find_variable(eds, 0x1801, 1)) == 0x40000280 + NODE_ID


def test_defaults_and_limits_fit_their_data_types(eds: ObjectDictionary) -> None:
    for var in variables(eds):
        if var.data_type not in dt.INTEGER_TYPES:
            continue
        type_low, type_high = dt.value_range(var.data_type)
        low = type_low if var.min is None else var.min
        high = type_high if var.max is None else var.max
        where = f"0x{var.index:04X}:{var.subindex:02X}"
        assert type_low <= low <= initial_value(var) <= high <= type_high, where


COMM_INDICES = [base + n for base in (0x1400, 0x1800) for n in range(4)]


@pytest.mark.parametrize("comm_index", COMM_INDICES)
def test_default_mappings_map_mappable_objects(eds: ObjectDictionary, comm_index: int) -> None:
    receive = comm_index < 0x1800
    for entry in layout_from_od_defaults(eds, comm_index).entries:
        var = find_variable(eds, entry.index, entry.sub)
        assert var.pdo_mappable and (var.writable if receive else var.readable)


def test_agrees_with_the_reference_dcf(eds: ObjectDictionary, reference: ObjectDictionary) -> None:
    compared, mismatches = 0, []
    for var in variables(eds):
        ref = find_variable(reference, var.index, var.subindex)
        if ref is None:
            continue
        compared += 1
        ours = (var.data_type, var.readable, var.writable, var.pdo_mappable)
        theirs = (ref.data_type, ref.readable, ref.writable, ref.pdo_mappable)
        if ours != theirs:
            mismatches.append(f"0x{var.index:04X}:{var.subindex:02X} {ours} != {theirs}")
    assert not mismatches
    assert compared > 100


def test_find_variable(reference: ObjectDictionary) -> None:
    assert find_variable(reference, 0x6040).name == "Controlword"
    assert find_variable(reference, 0x6040, 1) is None
    assert find_variable(reference, 0x1006) is None
    assert find_variable(reference, 0x1003, 5) is not None
    assert find_variable(reference, 0x1003, 6) is None  # arrays do not grow on lookup
    assert not has_object(reference, 0x1016, 3)


def test_dcf_parameter_value_wins_over_default(reference: ObjectDictionary) -> None:
    rated = find_variable(reference, 0x6076)
    assert (rated.default, initial_value(rated)) == (0, 512871)
    assert initial_value(find_variable(reference, 0x6041)) == 0x40  # no default, value only
