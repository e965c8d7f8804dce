"""Acceptance: the `canopen` package's master drives a virtual EPOS4 served in a thread.

canopen.Network + BaseNode402 (our EDS) on a python-can virtual channel, SimBench.serve in
its own thread (an independent master, as across processes); see the `canopen_master`
fixture.
"""

from __future__ import annotations

import pytest

from protocols.od import EPOS4_EDS_PATH
from protocols.sdo import SdoAbortCode
from sim.epos.drive import VirtualEpos4

NODE = 2
SYNC_PERIOD_S = 0.002  # wall-clock SYNC period of the master; each SYNC is 1 ms simulated


@pytest.fixture
def master(canopen_master):
    return canopen_master(VirtualEpos4(NODE, "motor1"), EPOS4_EDS_PATH)


def test_sdo_reads_writes_and_abort_codes(master):
    node, _abort_code = master.node, master.abort_code
    assert node.sdo[0x1000].raw == 0x00020192
    assert node.sdo[0x1008].raw == "EPOS4"  # segmented upload
    node.sdo[0x1017].raw = 100
    assert node.sdo[0x1017].raw == 100
    assert _abort_code(node.sdo.upload, 0x2FFF, 0) == SdoAbortCode.OBJECT_DOES_NOT_EXIST
    assert _abort_code(node.sdo.upload, 0x6071, 7) == SdoAbortCode.SUB_INDEX_DOES_NOT_EXIST
    assert _abort_code(node.sdo.download, 0x6041, 0, b"\x00\x00") \
        == SdoAbortCode.WRITE_OF_READ_ONLY
    assert _abort_code(node.sdo.download, 0x6071, 0, (3000).to_bytes(2, "little")) \
        == SdoAbortCode.VALUE_TOO_HIGH
    assert _abort_code(node.sdo.download, 0x6071, 0, bytes(4)) == SdoAbortCode.LENGTH_TOO_HIGH
    assert _abort_code(node.sdo.download, 0x6060, 0, b"\x02") \
        == SdoAbortCode.VALUE_RANGE_EXCEEDED


def test_cia402_states_modes_and_remapped_pdos(master):
    node, network, sim, _wait = master.node, master.network, master.sim, master.wait
    node.nmt.state = "PRE-OPERATIONAL"
    node.tpdo.read()
    node.rpdo.read()
    tpdo = node.tpdo[1]
    tpdo.clear()
    for index in (0x6041, 0x6061, 0x6064):
        tpdo.add_variable(index)
    tpdo.trans_type = 1
    tpdo.enabled = True
    rpdo = node.rpdo[1]
    rpdo.clear()
    rpdo.add_variable(0x6040)
    rpdo.add_variable(0x6071)
    rpdo.trans_type = 255  # applied the moment it arrives
    rpdo.enabled = True
    for n in (2, 3, 4):  # modes of operation by SDO, not by a synchronous RPDO
        node.rpdo[n].enabled = False
    node.tpdo.save()
    node.rpdo.save()
    assert [node.sdo[0x1A00][sub].raw for sub in range(4)] == [3, 0x60410010, 0x60610008,
                                                               0x60640020]
    node.setup_402_state_machine(read_pdos=False)
    node.nmt.state = "OPERATIONAL"
    network.sync.start(SYNC_PERIOD_S)
    assert tpdo.wait_for_reception(1.0) is not None
    assert node.state == "SWITCH ON DISABLED"

    node.op_mode = "CYCLIC SYNCHRONOUS TORQUE"
    assert node.op_mode == "CYCLIC SYNCHRONOUS TORQUE"
    node.state = "OPERATION ENABLED"
    assert node.state == "OPERATION ENABLED"
    rpdo["Target torque"].raw = 20  # 10 mN m
    rpdo.transmit()
    _wait(lambda: tpdo["Position actual value"].raw > 4096)  # the motor turns
    assert tpdo["Modes of operation display"].raw == 10

    node.op_mode = "CYCLIC SYNCHRONOUS VELOCITY"
    assert node.op_mode == "CYCLIC SYNCHRONOUS VELOCITY"
    assert node.sdo[0x6061].raw == 9
    node.op_mode = "PROFILED POSITION"
    assert node.sdo[0x6061].raw == 1

    network.sync.stop()  # no SYNC any more: commands and answers still act at once
    cycles = sim.cycles
    node.sdo[0x6040].raw = 0x07
    assert node.sdo[0x6041].raw & 0x6F == 0x23  # switched on
    rpdo["Controlword"].raw = 0x00
    rpdo.transmit()
    _wait(lambda: node.sdo[0x6041].raw & 0x4F == 0x40)  # switch on disabled
    assert sim.cycles == cycles
