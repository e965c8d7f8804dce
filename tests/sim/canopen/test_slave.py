"""SlaveNode: NMT, boot-up, heartbeat, EMCY, SDO service by state, PDO engine and remapping.

The node is a bare slave (no device behaviour) built from the shipped EPOS4-style EDS, on a
SimBench driven by a raw master.
"""

from __future__ import annotations

import struct

import pytest

from protocols.emcy import decode_emcy
from protocols.nmt import NmtCommand, NmtState
from protocols.od import EPOS4_EDS_PATH, load_od
from protocols.sdo import SdoAbortCode
from sim.canopen.slave import SlaveNode
from sim.plants.free_motor import FreeMotorParams, FreeMotorPlant
from sim.virtual_device import VirtualDevice

NODE = 4


@pytest.fixture
def raw(make_bench):
    device = VirtualDevice(SlaveNode(NODE, load_od(EPOS4_EDS_PATH, NODE)))
    return make_bench([device], FreeMotorPlant([FreeMotorParams()]))


def _ids(frames) -> list[int]:
    return [m.arbitration_id for m in frames]


def _node(raw) -> SlaveNode:
    return raw.sim.device(NODE).node


def test_boot_up_then_pre_operational_then_sdo_only(raw):
    assert [(m.arbitration_id, bytes(m.data)) for m in raw.frames] == [(0x704, b"\x00")]
    assert _node(raw).state is NmtState.PRE_OPERATIONAL
    assert raw.read(NODE, 0x1000) == 0x00020192
    assert raw.sync() == []  # no PDOs before OPERATIONAL
    raw.nmt(NmtCommand.START, NODE)
    assert _ids(raw.sync()) == [0x184, 0x284]
    raw.nmt(NmtCommand.STOP)
    assert _node(raw).state is NmtState.STOPPED
    assert raw.exchange(0x604, bytes((0x40, 0x00, 0x10, 0, 0, 0, 0, 0))) == []
    raw.nmt(NmtCommand.PRE_OPERATIONAL, NODE)
    assert raw.read(NODE, 0x1001) == 0


def test_nmt_for_another_node_is_ignored(raw):
    raw.nmt(NmtCommand.START, NODE + 1)
    assert _node(raw).state is NmtState.PRE_OPERATIONAL


def test_reset_node_restores_defaults_and_boots_again(raw):
    raw.write(NODE, 0x1017, 0, 50, 2)
    raw.write(NODE, 0x6071, 0, 123, 2)
    raw.nmt(NmtCommand.START, NODE)
    answer = raw.nmt(NmtCommand.RESET_NODE, NODE)
    assert [(m.arbitration_id, bytes(m.data)) for m in answer] == [(0x704, b"\x00")]
    assert _node(raw).state is NmtState.PRE_OPERATIONAL
    assert raw.read(NODE, 0x1017) == 0 and raw.read(NODE, 0x6071) == 0


def test_reset_communication_keeps_the_application_area(raw):
    raw.write(NODE, 0x1017, 0, 50, 2)
    raw.write(NODE, 0x6071, 0, 123, 2)
    raw.nmt(NmtCommand.RESET_COMMUNICATION, NODE)
    assert raw.read(NODE, 0x1017) == 0 and raw.read(NODE, 0x6071) == 123


def test_heartbeat_on_the_simulated_time_base(raw):
    raw.write(NODE, 0x1006, 0, 1000, 4)
    raw.write(NODE, 0x1017, 0, 20, 2)
    beats = []
    for cycle in range(1, 101):
        beats += [(cycle, bytes(m.data)) for m in raw.sync() if m.arbitration_id == 0x704]
        if cycle == 50:
            raw.nmt(NmtCommand.START, NODE)
    assert [c for c, _ in beats] == [20, 40, 60, 80, 100]
    assert [d for _, d in beats] == [b"\x7f", b"\x7f", b"\x05", b"\x05", b"\x05"]


def test_emcy_register_history_newest_first_and_clear(raw):
    emcy = _node(raw).emcy
    emcy.signal(0x8611)
    emcy.signal(0x3210)
    frames = [decode_emcy(bytes(m.data)) for m in raw.drain() if m.arbitration_id == 0x84]
    assert [(f.error_code, f.error_register) for f in frames] == [(0x8611, 0x81), (0x3210, 0x85)]
    assert raw.read(NODE, 0x1001) == 0x85 and raw.read(NODE, 0x603F) == 0x3210
    assert [raw.read(NODE, 0x1003, sub) for sub in range(4)] == [2, 0x3210, 0x8611, 0]
    assert raw.abort_code(raw.write, NODE, 0x1003, 0, 1, 1) == SdoAbortCode.VALUE_RANGE_EXCEEDED
    raw.write(NODE, 0x1003, 0, 0, 1)
    assert [raw.read(NODE, 0x1003, sub) for sub in range(3)] == [0, 0, 0]
    emcy.clear()
    (reset,) = raw.drain()
    assert decode_emcy(bytes(reset.data)).error_code == 0 and raw.read(NODE, 0x1001) == 0


def test_history_keeps_the_newest_five(raw):
    for code in range(0x1001, 0x1008):
        _node(raw).emcy.signal(code)
    assert [raw.read(NODE, 0x1003, sub) for sub in range(6)] == [5, 0x1007, 0x1006, 0x1005,
                                                                 0x1004, 0x1003]


def _remap_tpdo1(raw, entries, transmission_type=1):
    cob_id = raw.read(NODE, 0x1800, 1)
    raw.write(NODE, 0x1800, 1, cob_id | 1 << 31, 4)
    raw.write(NODE, 0x1A00, 0, 0, 1)
    for sub, entry in enumerate(entries, start=1):
        raw.write(NODE, 0x1A00, sub, entry, 4)
    raw.write(NODE, 0x1A00, 0, len(entries), 1)
    raw.write(NODE, 0x1800, 2, transmission_type, 1)
    raw.write(NODE, 0x1800, 1, cob_id & ~(1 << 31), 4)


def test_remapped_tpdo_carries_the_new_mapping(raw):
    _remap_tpdo1(raw, [0x60610008, 0x60410010, 0x60770010], transmission_type=3)
    store = _node(raw).store
    store.set(0x6061, 0, 9)
    store.set(0x6041, 0, 0x1237)
    store.set(0x6077, 0, -5)
    raw.nmt(NmtCommand.START, NODE)
    sent = [[bytes(m.data) for m in raw.sync() if m.arbitration_id == 0x184] for _ in range(6)]
    assert sent == [[], [], [struct.pack("<bHh", 9, 0x1237, -5)], [], [],
                    [struct.pack("<bHh", 9, 0x1237, -5)]]


def test_remapping_is_refused_outside_the_procedure(raw):
    code = raw.abort_code
    assert code(raw.write, NODE, 0x1A00, 0, 0, 1) == SdoAbortCode.DEVICE_STATE  # PDO valid
    cob_id = raw.read(NODE, 0x1800, 1)
    raw.write(NODE, 0x1800, 1, cob_id | 1 << 31, 4)
    assert code(raw.write, NODE, 0x1A00, 1, 0x60640020, 4) == SdoAbortCode.DEVICE_STATE  # count
    raw.write(NODE, 0x1A00, 0, 0, 1)
    assert code(raw.write, NODE, 0x1A00, 1, 0x10000020, 4) == SdoAbortCode.CANNOT_BE_MAPPED
    assert code(raw.write, NODE, 0x1A00, 1, 0x2FFF0020, 4) == SdoAbortCode.CANNOT_BE_MAPPED
    assert code(raw.write, NODE, 0x1A00, 1, 0x60640010, 4) == SdoAbortCode.CANNOT_BE_MAPPED
    for sub in (1, 2, 3):
        raw.write(NODE, 0x1A00, sub, 0x60640020, 4)
    assert code(raw.write, NODE, 0x1A00, 0, 3, 1) == SdoAbortCode.PDO_LENGTH_EXCEEDED
    assert code(raw.write, NODE, 0x1A00, 0, 9, 1) == SdoAbortCode.VALUE_TOO_HIGH
    assert code(raw.write, NODE, 0x1800, 2, 250, 1) == SdoAbortCode.VALUE_RANGE_EXCEEDED
    assert code(raw.write, NODE, 0x1600, 0, 0, 1) == SdoAbortCode.DEVICE_STATE  # RPDO1 valid
    raw.write(NODE, 0x1400, 1, 0x80000204, 4)
    raw.write(NODE, 0x1600, 0, 0, 1)
    assert code(raw.write, NODE, 0x1600, 1, 0x60410010, 4) == SdoAbortCode.CANNOT_BE_MAPPED


def test_cob_id_of_a_valid_pdo_cannot_change(raw):
    assert raw.abort_code(raw.write, NODE, 0x1800, 1, 0x40000190, 4) \
        == SdoAbortCode.VALUE_RANGE_EXCEEDED
    raw.write(NODE, 0x1800, 1, 0xC0000184, 4)
    raw.write(NODE, 0x1800, 1, 0x40000190, 4)  # new identifier while invalid, then valid
    raw.nmt(NmtCommand.START, NODE)
    assert 0x190 in _ids(raw.sync())


def test_mapping_changes_are_refused_while_operational(raw):
    raw.write(NODE, 0x1800, 1, 0xC0000184, 4)
    raw.nmt(NmtCommand.START, NODE)
    assert raw.abort_code(raw.write, NODE, 0x1A00, 0, 0, 1) == SdoAbortCode.DEVICE_STATE


def test_event_tpdo_is_sent_on_change_only_after_its_inhibit_time(raw):
    _remap_tpdo1(raw, [0x60410010], transmission_type=255)
    raw.write(NODE, 0x1006, 0, 1000, 4)
    raw.write(NODE, 0x1800, 1, 0xC0000184, 4)
    raw.write(NODE, 0x1800, 3, 30, 2)  # 3 ms
    raw.write(NODE, 0x1800, 1, 0x40000184, 4)
    start = raw.nmt(NmtCommand.START, NODE)
    assert _ids(start) == [0x184]  # sent on entering OPERATIONAL
    store = _node(raw).store
    cycles = []
    for cycle in range(1, 9):
        if cycle in (1, 6):
            store.set(0x6041, 0, 0x100 + cycle)
        if 0x184 in _ids(raw.sync()):
            cycles.append(cycle)
    assert cycles == [3, 6]


def test_sync_rpdo_applies_at_sync_event_rpdo_at_once(raw):
    store = _node(raw).store
    raw.nmt(NmtCommand.START, NODE)
    raw.exchange(0x204, struct.pack("<Hh", 0x06, 42))  # RPDO1: synchronous (type 1)
    assert store.get(0x6071) == 0
    raw.sync()
    assert (store.get(0x6040), store.get(0x6071)) == (0x06, 42)
    raw.nmt(NmtCommand.PRE_OPERATIONAL, NODE)
    raw.write(NODE, 0x1402, 2, 255, 1)  # RPDO3 (target velocity) event-driven
    raw.nmt(NmtCommand.START, NODE)
    raw.exchange(0x404, struct.pack("<i", -1000))
    assert store.get(0x60FF) == -1000


def test_short_rpdo_is_dropped_with_emcy_8210(raw):
    raw.nmt(NmtCommand.START, NODE)
    raw.exchange(0x204, b"\x06")
    raw.sync()
    emcys = [decode_emcy(bytes(m.data)) for m in raw.frames if m.arbitration_id == 0x84]
    assert [e.error_code for e in emcys] == [0x8210] and _node(raw).store.get(0x6040) == 0


def test_acyclic_synchronous_tpdo_goes_out_at_sync_after_a_change(raw):
    _remap_tpdo1(raw, [0x60410010], transmission_type=0)
    raw.nmt(NmtCommand.START, NODE)
    store = _node(raw).store
    cycles = []
    for cycle in range(1, 7):
        if cycle == 4:
            store.set(0x6041, 0, 0x0237)
        if 0x184 in _ids(raw.sync()):
            cycles.append(cycle)
    assert cycles == [1, 4]
