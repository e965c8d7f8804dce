"""The simulated EPOS4: what it does differently from the CiA 402 drive it is built on.

Software limits that fault, the current-threshold homing methods with 0x30B0-0x30B2, the
rated torque in micro-N m, the motor-data torque limit, and a drive from maxon's DCF of a real
EPOS4 (tests/sim/cia402/test_drive.py runs the CiA 402 behaviour on the EPOS4 too). A raw
master writes objects by SDO and sends SYNC; the drive sits on a free motor of the shipped
EPOS4-style EDS.
"""

from __future__ import annotations

import math

import pytest

from protocols.cia402 import Mode, State
from protocols.nmt import NmtCommand
from protocols.objects import EPOS4_NOMINAL_CURRENT, EPOS4_OUTPUT_CURRENT_LIMIT
from sim.epos.drive import VirtualEpos4
from sim.plants.free_motor import FreeMotorParams, FreeMotorPlant

NODE = 1


def _bench(make_bench, **params):
    """Raw master on a started drive over a free motor with `params`."""
    raw = make_bench([VirtualEpos4(NODE, "motor1")], FreeMotorPlant([FreeMotorParams(**params)]))
    raw.nmt(NmtCommand.START, NODE)
    return raw

@pytest.fixture
def raw(make_bench):
    return _bench(make_bench)


def test_targets_outside_the_software_limits_fault(raw):
    drive = raw.sim.device(NODE)
    raw.write(NODE, 0x607D, 1, -1000, 4, signed=True)
    raw.write(NODE, 0x607D, 2, 1000, 4, signed=True)
    raw.enable(NODE, Mode.CSP)
    drive.node.store.set(0x607A, 0, 900)
    raw.sync(5)
    assert raw.drive_state(NODE) is State.OPERATION_ENABLED
    drive.node.store.set(0x607A, 0, 1100)
    raw.sync()
    assert raw.drive_state(NODE) is State.FAULT and raw.read(NODE, 0x603F) == 0x8A82
    assert raw.emcy_codes(NODE) == [0x8A82]
    raw.write(NODE, 0x6040, 0, 0x00, 2)
    raw.write(NODE, 0x6040, 0, 0x80, 2)  # fault reset on the rising edge of bit 7
    assert raw.drive_state(NODE) is State.SWITCH_ON_DISABLED and raw.read(NODE, 0x603F) == 0
    assert raw.emcy_codes(NODE) == [0x8A82, 0x0000]
    raw.enable(NODE, Mode.PPM)
    raw.write(NODE, 0x607A, 0, -2000, 4, signed=True)
    raw.write(NODE, 0x6040, 0, 0x1F, 2)
    assert raw.drive_state(NODE) is State.FAULT and raw.emcy_codes(NODE)[-1] == 0x8A82


def test_homing_on_a_hard_stop_by_current_threshold(make_bench):
    raw = _bench(make_bench, stop_low_rad=-2.0)
    raw.write(NODE, 0x6098, 0, -4 & 0xFF, 1)
    raw.write(NODE, 0x6099, 1, 300, 4)  # rpm
    raw.enable(NODE, Mode.HMM)
    raw.write(NODE, 0x6040, 0, 0x1F, 2)
    cycles = 0
    while raw.read(NODE, 0x6041) & 0x1000 == 0:
        raw.sync()
        cycles += 1
        assert cycles < 1000, "homing did not finish"
    # 2 rad at 300 rpm (31.4 rad/s) after a 1000 rpm/s ramp: about 0.22 s to the stop
    assert 150 < cycles < 400
    assert raw.sim.plant.axis_position_rad(0) == pytest.approx(-2.0, abs=1e-3)
    raw.sync()
    assert abs(raw.read(NODE, 0x6064, signed=True)) <= 2
    assert raw.sim.device(NODE).loops.demand_nm == pytest.approx(0.0, abs=0.06)


def test_dropping_the_homing_start_bit_interrupts_homing(make_bench):
    raw = _bench(make_bench, stop_high_rad=5.0)
    raw.write(NODE, 0x6098, 0, -3 & 0xFF, 1)
    raw.enable(NODE, Mode.HMM)
    raw.write(NODE, 0x6040, 0, 0x1F, 2)
    raw.sync(100)
    assert raw.read(NODE, 0x6041) & 0x1400 == 0  # in progress
    raw.write(NODE, 0x6040, 0, 0x0F, 2)
    assert raw.read(NODE, 0x6041) & 0x1400 == 0x0400  # interrupted
    raw.sync(200)
    assert abs(raw.read(NODE, 0x606C, signed=True)) < 5


def test_a_drive_from_the_reference_dcf_boots_answers_and_runs(make_bench, reference_dcf):
    drive = VirtualEpos4(NODE, 0, od_path=reference_dcf)
    raw = make_bench([drive], FreeMotorPlant([FreeMotorParams(stop_high_rad=3.0)]))
    assert [(m.arbitration_id, bytes(m.data)) for m in raw.frames] == [(0x701, b"\x00")]
    assert raw.read(NODE, 0x1018, 1) == 0xFB  # maxon
    assert raw.upload(NODE, 0x1008).startswith(b"EPOS4")
    assert not drive.node.store.has(0x1006)
    raw.write(NODE, 0x60C2, 1, 2, 1)
    raw.write(NODE, 0x60C2, 2, -3 & 0xFF, 1)  # 2 * 10^-3 s per SYNC
    raw.nmt(NmtCommand.START, NODE)
    raw.enable(NODE, Mode.CSV)
    raw.write(NODE, 0x60FF, 0, -500, 4, signed=True)
    frames = raw.sync(100)
    assert raw.sim.plant.time_s == pytest.approx(0.2)
    assert {m.arbitration_id for m in frames} >= {0x181}
    assert raw.read(NODE, 0x606C, signed=True) == pytest.approx(-500, abs=10)
    # homing -3 against the stop at 3 rad: 0x30B2 threshold (mA) with 0x3001:05 (uN m/A),
    # then 0x30B1 increments back off the stop; the home position 0x30B0 is 0
    increments_per_rad = drive.increments_per_rev / (2 * math.pi)
    raw.write(NODE, 0x30B1, 0, round(0.5 * increments_per_rad), 4, signed=True)
    raw.write(NODE, 0x6098, 0, -3 & 0xFF, 1)
    raw.write(NODE, 0x6099, 1, 600, 4)  # rpm
    raw.write(NODE, 0x6060, 0, Mode.HMM, 1)
    raw.write(NODE, 0x6040, 0, 0x1F, 2)
    for _ in range(2000):
        raw.sync()
        if raw.read(NODE, 0x6041) & 0x1400 == 0x1400:
            break
    assert raw.read(NODE, 0x6041) & 0x1400 == 0x1400
    assert raw.sim.plant.axis_position_rad(0) == pytest.approx(2.5, abs=0.01)
    assert abs(raw.read(NODE, 0x6064, signed=True)) <= 10


def test_rated_torque_is_in_micro_nm(make_bench):
    raw = make_bench([VirtualEpos4(NODE, "motor1", rated_torque_uNm=300_000)],
                     FreeMotorPlant([FreeMotorParams()]))
    raw.nmt(NmtCommand.START, NODE)
    assert raw.read(NODE, 0x6076) == 300_000
    raw.enable(NODE, Mode.CST)
    raw.write(NODE, 0x6071, 0, 100, 2, signed=True)  # 10 % of 0.3 N m
    raw.sync(20)
    assert raw.sim.plant.read_sensor("motor1_torque_nm") == pytest.approx(0.03, rel=1e-6)


def test_without_max_torque_the_limit_is_the_output_current_limit(make_bench, reference_dcf):
    drive = VirtualEpos4(NODE, 0, od_path=reference_dcf)
    store = drive.node.store
    assert not store.has(0x6072)
    nominal_ma = store.integer(*EPOS4_NOMINAL_CURRENT)
    store.commission(*EPOS4_OUTPUT_CURRENT_LIMIT, 3 * nominal_ma)
    make_bench([drive], FreeMotorPlant([FreeMotorParams()]))
    assert drive.loops.limit_nm == pytest.approx(3 * 0.512871)
