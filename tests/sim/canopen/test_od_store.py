"""ObjectStore: access rights, CiA 301 abort codes, limits, hooks, resets, DCF values."""

from __future__ import annotations

import pytest

from protocols.od import EPOS4_EDS_PATH, load_od
from protocols.sdo import SdoAbortCode
from sim.canopen.od_store import ObjectAccessError, ObjectStore


@pytest.fixture
def store() -> ObjectStore:
    return ObjectStore(load_od(EPOS4_EDS_PATH, 3), 3)


def _abort(call, *args) -> int:
    with pytest.raises(ObjectAccessError) as caught:
        call(*args)
    return caught.value.code


def test_missing_object_and_sub_index_have_their_own_codes(store):
    assert _abort(store.upload, 0x2FFF, 0) == SdoAbortCode.OBJECT_DOES_NOT_EXIST
    assert _abort(store.upload, 0x6071, 1) == SdoAbortCode.SUB_INDEX_DOES_NOT_EXIST


def test_access_rights(store):
    assert _abort(store.download, 0x6041, 0, b"\x00\x00") == SdoAbortCode.WRITE_OF_READ_ONLY
    assert _abort(store.download, 0x1005, 0, bytes(4)) == SdoAbortCode.WRITE_OF_READ_ONLY
    store.download(0x6040, 0, b"\x06\x00")  # rw
    store.download(0x6071, 0, b"\x10\x00")  # rww
    assert store.get(0x6071) == 16


def test_write_only_objects_cannot_be_read():
    od = load_od(EPOS4_EDS_PATH, 3)
    od[0x6040].access_type = "wo"
    store = ObjectStore(od, 3)
    assert _abort(store.upload, 0x6040, 0) == SdoAbortCode.READ_OF_WRITE_ONLY
    store.download(0x6040, 0, b"\x06\x00")


def test_length_and_range_checks(store):
    assert _abort(store.download, 0x6071, 0, b"\x01") == SdoAbortCode.LENGTH_TOO_LOW
    assert _abort(store.download, 0x6071, 0, bytes(4)) == SdoAbortCode.LENGTH_TOO_HIGH
    store.download(0x6071, 0, bytes(4), size_indicated=False)  # expedited, size not given
    assert _abort(store.download, 0x6071, 0, (2001).to_bytes(2, "little")) \
        == SdoAbortCode.VALUE_TOO_HIGH
    assert _abort(store.download, 0x6071, 0, (-2001).to_bytes(2, "little", signed=True)) \
        == SdoAbortCode.VALUE_TOO_LOW


def test_a_vetoing_hook_restores_the_value(store):
    seen = []

    def hook(new, previous):
        seen.append((new, previous))
        if new > 100:
            raise ObjectAccessError(SdoAbortCode.VALUE_RANGE_EXCEEDED)

    store.on_write(0x6071, 0, hook)
    store.download(0x6071, 0, (50).to_bytes(2, "little"))
    assert _abort(store.download, 0x6071, 0, (150).to_bytes(2, "little")) \
        == SdoAbortCode.VALUE_RANGE_EXCEEDED
    assert store.get(0x6071) == 50 and seen == [(50, 0), (150, 50)]
    with pytest.raises(ValueError, match="already has a write hook"):
        store.on_write(0x6071, 0, hook)


def test_reset_restores_power_on_values_of_the_area_only(store):
    store.set(0x1017, 0, 250)
    store.set(0x6071, 0, 7)
    store.commission(0x6076, 0, 123_456)
    store.set(0x6076, 0, 1)
    store.reset(0x1000, 0x1FFF)
    assert store.get(0x1017) == 0 and store.get(0x6071) == 7
    store.reset(0x0000, 0xFFFF)
    assert store.get(0x6071) == 0 and store.get(0x6076) == 123_456


def test_node_relative_values_follow_the_node_id(store):
    assert store.get(0x1800, 1) == 0x40000183 and store.get(0x1400, 1) == 0x203


def test_dcf_parameter_values_are_moved_to_another_node_id(reference_dcf):
    store = ObjectStore(load_od(reference_dcf, 5), 5)
    assert store.get(0x1800, 1) == 0x185 and store.get(0x1014) == 0x85
    assert store.get(0x1800, 2) == 1  # the DCF's ParameterValue, not the EDS default 255
