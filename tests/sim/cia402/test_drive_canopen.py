"""Acceptance: the `canopen` package's BaseNode402, an independent master, drives the plain
CiA 402 drive (its own EDS, no vendor objects) served in a thread over a free motor.

Each SYNC the master sends (every 2 ms of wall clock) is 1 ms simulated. RPDO1 (controlword,
target torque) and RPDO2 (target position) are made event-driven, so a value acts when it
arrives; modes of operation go by SDO; TPDO1 carries statusword, mode display and position.
"""

from __future__ import annotations

import pytest

from protocols.objects import EPOS4_CURRENT_THRESHOLD_HOMING, EPOS4_MOTOR_DATA
from protocols.od import CIA402_EDS_PATH
from protocols.sdo import SdoAbortCode
from sim.cia402.drive import VirtualCia402Drive

NODE = 3
SYNC_PERIOD_S = 0.002


@pytest.fixture
def master(canopen_master):
    return canopen_master(VirtualCia402Drive(NODE, "motor1"), CIA402_EDS_PATH)


def test_the_plain_drive_answers_as_a_cia402_device_without_vendor_objects(master):
    node = master.node
    assert not [index for index in node.object_dictionary.indices if 0x2000 <= index < 0x6000]
    assert node.sdo[0x1000].raw == 0x00020192  # CiA 402 servo drive
    assert node.sdo[0x1008].raw == "CiA 402 servo drive"
    assert node.sdo[0x6076].raw == 500  # mN m
    assert node.sdo[0x6502].raw == 0x3A5  # PPM, PVM, HMM, CSP, CSV, CST
    for index in (EPOS4_MOTOR_DATA, EPOS4_CURRENT_THRESHOLD_HOMING):
        assert master.abort_code(node.sdo.upload, index, 0) \
            == SdoAbortCode.OBJECT_DOES_NOT_EXIST


def test_basenode402_enables_it_switches_modes_and_runs_csp_and_cst(master):
    node, network, wait = master.node, master.network, master.wait
    node.nmt.state = "PRE-OPERATIONAL"
    node.tpdo.read()
    node.rpdo.read()
    tpdo = node.tpdo[1]
    tpdo.clear()
    for index in (0x6041, 0x6061, 0x6064):
        tpdo.add_variable(index)
    tpdo.trans_type = 1
    tpdo.enabled = True
    for n in (1, 2):
        node.rpdo[n].trans_type = 255  # applied the moment it arrives
    for n in (3, 4):  # target velocity not needed; modes of operation by SDO
        node.rpdo[n].enabled = False
    node.tpdo.save()
    node.rpdo.save()
    control, target = node.rpdo[1], node.rpdo[2]
    node.setup_402_state_machine(read_pdos=False)
    node.nmt.state = "OPERATIONAL"
    network.sync.start(SYNC_PERIOD_S)
    assert tpdo.wait_for_reception(1.0) is not None
    assert node.state == "SWITCH ON DISABLED"

    node.op_mode = "CYCLIC SYNCHRONOUS POSITION"
    assert node.op_mode == "CYCLIC SYNCHRONOUS POSITION"
    node.state = "OPERATION ENABLED"
    assert node.state == "OPERATION ENABLED"
    for position in (1000, 2500, 4000):  # steps inside the following error window (2000)
        target["Target position"].raw = position
        target.transmit()
        wait(lambda position=position: abs(tpdo["Position actual value"].raw - position) <= 2)
    assert node.state == "OPERATION ENABLED"
    assert tpdo["Modes of operation display"].raw == 8

    node.op_mode = "CYCLIC SYNCHRONOUS TORQUE"  # switched while enabled
    assert node.op_mode == "CYCLIC SYNCHRONOUS TORQUE"
    assert node.state == "OPERATION ENABLED"
    control["Target torque"].raw = 20  # 10 mN m
    control.transmit()
    wait(lambda: tpdo["Position actual value"].raw > 4000 + 4096)  # the motor turns
    assert tpdo["Modes of operation display"].raw == 10
    assert node.sdo[0x6077].raw == 20

    node.state = "SWITCH ON DISABLED"
    assert node.state == "SWITCH ON DISABLED"
