"""Epos4Drive end to end against the simulated bench (SimBench + virtual EPOS4), in-process:
what depends on the EPOS4's units (torque, velocity, acceleration) and objects.

One thread pumps both ends (MasterNetwork(idle=sim.poll)); the Lockstep helper of conftest.py
produces SYNC and waits for every TPDO of a cycle. The same tests could be pointed at a real
EPOS4 by replacing the bus pair and dropping the simulated plant.
"""

from __future__ import annotations

import math

import pytest

import sim.epos.drive as sim_epos
import sim.plants.free_motor as free_motor
from drivers.drive_config import DriveConfig
from drivers.drive_limits import DriveLimits
from drivers.epos import Epos4Drive
from drivers.errors import SdoAbortError
from drivers.network import MasterNetwork
from protocols.cia402 import Mode, State
from protocols.nmt import NmtState
from protocols.objects import (
    COMMUNICATION_CYCLE_PERIOD,
    EPOS4_CURRENT_THRESHOLD_HOMING,
    HOMING_METHOD,
    INTERPOLATION_TIME_PERIOD,
    MAX_MOTOR_SPEED,
    MAX_PROFILE_VELOCITY,
    MAX_TORQUE,
    MOTOR_RATED_TORQUE,
    PRODUCER_HEARTBEAT_TIME,
    PROFILE_ACCELERATION,
    PROFILE_VELOCITY,
    RPDO_COMMUNICATION,
    TPDO_COMMUNICATION,
    TPDO_MAPPING,
)
from protocols.od import EPOS4_EDS_PATH, load_od
from protocols.units import DriveUnits

NODE_ID = 1
UNITS = DriveUnits(increments_per_rev=4096, rated_torque_uNm=500_000)
LIMITS = DriveLimits(position_rad=(-50.0, 50.0), velocity_rad_s=200.0, torque_nm=0.5)
CONFIG = DriveConfig(boot_timeout_s=0.3, sdo_timeout_s=0.1)


@pytest.fixture
def single(lockstep_bench):
    """A configured drive on a free motor: (drive, sim, lockstep, transmitted frames)."""
    sent = []
    sim, network, clock = lockstep_bench(
        [sim_epos.VirtualEpos4(NODE_ID, 0)],
        free_motor.FreeMotorPlant([free_motor.FreeMotorParams()]),
        on_frame=lambda msg, tx: sent.append(msg) if tx else None)
    drive = Epos4Drive(network, NODE_ID, load_od(EPOS4_EDS_PATH, NODE_ID), UNITS, LIMITS, CONFIG)
    drive.configure()
    clock.add(drive)
    return drive, sim, clock, sent


def test_configure_writes_cycle_heartbeat_and_pdo_mapping(single):
    drive, sim, clock, _ = single
    store = sim.device(NODE_ID).node.store
    assert store.get(COMMUNICATION_CYCLE_PERIOD) == 1000
    assert store.get(PRODUCER_HEARTBEAT_TIME) == 100
    assert store.get(MOTOR_RATED_TORQUE) == UNITS.rated_torque_uNm
    assert store.get(MAX_MOTOR_SPEED) == round(LIMITS.velocity_rad_s * 60 / (2 * math.pi))
    assert [store.get(TPDO_MAPPING, sub) for sub in range(3)] == [2, 0x60410010, 0x60640020]
    assert [store.get(TPDO_MAPPING + 1, sub) for sub in range(3)] == [2, 0x606C0020,
                                                                      0x60770010]
    assert store.get(TPDO_COMMUNICATION, 2) == 1
    assert store.get(TPDO_COMMUNICATION, 1) & 0x7FF == 0x181
    assert store.get(TPDO_COMMUNICATION + 2, 1) >> 31 == 1
    assert store.get(RPDO_COMMUNICATION + 3, 1) >> 31 == 1
    assert store.get(RPDO_COMMUNICATION, 2) == 255
    assert drive.expected_tpdo_cob_ids == (0x181, 0x281)
    clock.step()
    assert drive.fresh and drive.state is State.SWITCH_ON_DISABLED
    assert sim.device(NODE_ID).node.state is NmtState.OPERATIONAL


def test_cst_torque_accelerates_the_motor(single):
    drive, _, clock, sent = single
    drive.set_mode(Mode.CST)
    drive.enable()
    torque_nm = 0.005
    clock.run(100, lambda: drive.set_target_torque(torque_nm))
    assert drive.torque_nm == pytest.approx(torque_nm, abs=UNITS.permille_to_nm(1))
    # J = 1e-5 kg m^2, 0.1 s of 5 mN m less 1 mN m Coulomb friction: about 40 rad/s
    assert drive.velocity_rad_s == pytest.approx(40.0, rel=0.1)
    assert drive.position_rad > 1.0
    rpdos = [msg for msg in sent if msg.arbitration_id == 0x201]  # CST: the torque alone
    assert len(rpdos) >= 100 and bytes(rpdos[-1].data) == (10).to_bytes(2, "little")


def test_csp_follows_a_position_ramp(single):
    drive, _, clock, _ = single
    drive.set_mode(Mode.CSP)
    drive.enable()
    targets = [0.02 * k for k in range(1, 301)]  # 20 rad/s for 0.3 s
    for target in targets:
        clock.step(lambda target=target: drive.set_target_position(target))
    clock.run(200)
    assert drive.position_rad == pytest.approx(targets[-1], abs=0.05)


def test_csv_reaches_the_target_velocity(single):
    drive, _, clock, _ = single
    drive.set_mode(Mode.CSV)
    drive.enable()
    clock.run(300, lambda: drive.set_target_velocity(30.0))
    assert drive.velocity_rad_s == pytest.approx(30.0, abs=1.0)


def test_ppm_move_waits_for_target_reached(single):
    drive, _, clock, _ = single
    drive.move_to(10.0, velocity_rad_s=100.0, timeout_s=2.0, step=clock.step)
    assert drive.mode is Mode.PPM
    assert drive.position_rad == pytest.approx(10.0, abs=0.05)
    drive.move_to(-5.0, timeout_s=2.0, step=clock.step)
    assert drive.position_rad == pytest.approx(-5.0, abs=0.05)


def test_device_abort_carries_code_meaning_and_object(single):
    drive, _, _, _ = single
    with pytest.raises(SdoAbortError, match=r"node 1: SDO abort 0x06090030 \(value range of "
                                            r"parameter exceeded\) at 0x6098:00$"):
        drive.sdo.write(HOMING_METHOD, 0, 99)  # a homing method the drive does not know


def test_safe_stop_leaves_a_moving_drive_disabled_and_never_raises(single):
    drive, sim, clock, _ = single
    drive.set_mode(Mode.CSV)
    drive.enable()
    clock.run(100, lambda: drive.set_target_velocity(50.0))
    drive.safe_stop(step=clock.step)  # quick-stop ramp (cycled), then disable voltage
    assert drive.state is State.SWITCH_ON_DISABLED
    assert abs(drive.velocity_rad_s) < 5.0
    clock.run(50)  # the coasting remainder dies out in friction
    assert abs(drive.velocity_rad_s) < 0.1
    sim.device(NODE_ID).node.silent = True
    sim._rebuild_routes()
    drive.safe_stop()  # nobody answers: logs, does not raise


def is_sdo_abort(msg) -> bool:
    function = msg.arbitration_id & 0x780
    return function in (0x580, 0x600) and msg.dlc == 8 and msg.data[0] >> 5 == 4


def test_reference_dcf_node_configures_without_a_single_sdo_abort(lockstep_bench, reference_dcf):
    """A node described by maxon's own DCF of an EPOS4 50/15 (no 0x1006, no 0x6072, TPDO
    communication records with sub-indices 0-3 only) is configured and run without one abort."""
    frames = []
    sim, network, clock = lockstep_bench(
        [sim_epos.VirtualEpos4(NODE_ID, 0, od_path=reference_dcf)],
        free_motor.FreeMotorPlant([free_motor.FreeMotorParams()]),
        on_frame=lambda msg, tx: frames.append(msg))
    od = load_od(reference_dcf, NODE_ID)
    assert COMMUNICATION_CYCLE_PERIOD not in od and MAX_TORQUE not in od
    drive = Epos4Drive(network, NODE_ID, od, UNITS, LIMITS, CONFIG)
    drive.configure()
    clock.add(drive)
    store = sim.device(NODE_ID).node.store
    assert (store.get(INTERPOLATION_TIME_PERIOD, 1),
            store.get(INTERPOLATION_TIME_PERIOD, 2)) == (1, -3)  # 1 ms, as 0x1006 is absent
    drive.set_mode(Mode.CST)
    drive.enable()
    clock.run(50, lambda: drive.set_target_torque(0.005))
    assert drive.velocity_rad_s > 10.0
    drive.move_to(2.0, timeout_s=2.0, step=clock.step)
    drive.safe_stop(step=clock.step)
    assert drive.state is State.SWITCH_ON_DISABLED
    assert [msg for msg in frames if is_sdo_abort(msg)] == []


def test_three_drives_in_lock_step_see_every_tpdo_of_every_cycle(lockstep_bench):
    """The benchmark scenario: 3 drives, 1 SYNC + 6 TPDO + 3 RPDO per cycle, PD in CST."""
    nodes = (1, 2, 3)
    plant = free_motor.FreeMotorPlant([free_motor.FreeMotorParams(coulomb_nm=0.0)] * 3)
    _, network, clock = lockstep_bench([sim_epos.VirtualEpos4(n, n - 1) for n in nodes], plant)
    drives = [Epos4Drive(network, n, load_od(EPOS4_EDS_PATH, n), UNITS, LIMITS, CONFIG)
              for n in nodes]
    for drive in drives:
        drive.configure()
        drive.set_mode(Mode.CST)
        drive.enable()
    clock.add(*drives)
    setpoints = {1: 0.5, 2: 1.0, 3: 1.5}
    stale = []

    def control() -> None:
        stale.extend(d.node_id for d in drives if not d.fresh)
        for d in drives:  # 50 rad/s natural frequency on J = 1e-5 kg m^2
            d.set_target_torque(0.025 * (setpoints[d.node_id] - d.position_rad)
                                - 8e-4 * d.velocity_rad_s)

    clock.run(400, control)
    assert stale == []
    assert network.sync_count == 400
    for d in drives:
        assert d.position_rad == pytest.approx(setpoints[d.node_id], abs=0.01)


def test_configuration_is_in_micro_newton_metres_rpm_and_rpm_per_s(bus_pair):
    drive = Epos4Drive(MasterNetwork(bus_pair[0]), NODE_ID, load_od(EPOS4_EDS_PATH, NODE_ID),
                       UNITS, LIMITS, CONFIG)
    writes = {(index, sub): value for index, sub, value in drive.configuration_writes()}
    rpm_per_rad_s = 60 / (2 * math.pi)
    assert writes[(MOTOR_RATED_TORQUE, 0)] == 500_000
    assert writes[(MAX_PROFILE_VELOCITY, 0)] == round(200.0 * rpm_per_rad_s) == 1910
    assert writes[(MAX_MOTOR_SPEED, 0)] == 1910
    assert writes[(PROFILE_VELOCITY, 0)] == 1910
    assert writes[(PROFILE_ACCELERATION, 0)] == round(1000.0 * rpm_per_rad_s)
    assert writes[(MAX_TORQUE, 0)] == 1000


def test_current_threshold_homing_is_an_epos4_method(lockstep_bench, reference_dcf):
    """The reference DCF has 0x30B2; the homing methods -1..-4 reach 0x6098."""
    sim, network, clock = lockstep_bench(
        [sim_epos.VirtualEpos4(NODE_ID, 0, od_path=reference_dcf)],
        free_motor.FreeMotorPlant([free_motor.FreeMotorParams()]))
    drive = Epos4Drive(network, NODE_ID, load_od(reference_dcf, NODE_ID), UNITS, LIMITS, CONFIG)
    drive.configure()
    clock.add(drive)
    store = sim.device(NODE_ID).node.store
    drive.set_homing_current_threshold(0.25)
    assert store.get(EPOS4_CURRENT_THRESHOLD_HOMING) == 250
    drive.start_homing(-3, 1.0, 0.5, 10.0)
    assert drive.mode is Mode.HMM and store.get(HOMING_METHOD) == -3
    with pytest.raises(ValueError, match="homing current threshold must be positive"):
        drive.set_homing_current_threshold(0.0)
    drive.safe_stop(step=clock.step)
    assert drive.state is State.SWITCH_ON_DISABLED
