"""EposDrive end to end against the simulated bench (SimBench + virtual EPOS4), in-process.

One thread pumps both ends (MasterNetwork(idle=sim.poll)); the Lockstep helper of conftest.py
produces SYNC and waits for every TPDO of a cycle. The same tests could be pointed at a real
EPOS4 by replacing the bus pair and dropping the simulated plant.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import sim.epos.drive as sim_epos
import sim.faults as faults
import sim.plants.free_motor as free_motor
from drivers.epos import DriveConfig, DriveLimits, EposDrive
from drivers.errors import (
    BusTimeout,
    DeviceFaultError,
    HeartbeatLostError,
    NodeMissingError,
    SafetyLimitError,
    SdoAbortError,
)
from protocols.cia402 import Mode, State
from protocols.nmt import NmtState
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
    drive = EposDrive(network, NODE_ID, load_od(EPOS4_EDS_PATH, NODE_ID), UNITS, LIMITS, CONFIG)
    drive.configure()
    clock.add(drive)
    return drive, sim, clock, sent


def test_configure_writes_cycle_heartbeat_and_pdo_mapping(single):
    drive, sim, clock, _ = single
    store = sim.device(NODE_ID).node.store
    assert store.get(0x1006) == 1000 and store.get(0x1017) == 100
    assert store.get(0x6076) == UNITS.rated_torque_uNm
    assert [store.get(0x1A00, sub) for sub in range(4)] == [3, 0x60410010, 0x60640020,
                                                            0x60770010]
    assert store.get(0x1800, 2) == 1 and store.get(0x1800, 1) & 0x7FF == 0x181
    assert store.get(0x1802, 1) >> 31 == 1 and store.get(0x1403, 1) >> 31 == 1
    assert store.get(0x1400, 2) == 255
    assert drive.expected_tpdo_cob_ids == (0x181, 0x281)
    clock.step()
    assert drive.fresh and drive.state is State.SWITCH_ON_DISABLED
    assert sim.device(NODE_ID).node.state is NmtState.OPERATIONAL


def test_enable_disable_and_quick_stop(single):
    drive, _, clock, _ = single
    drive.enable()
    clock.step()
    assert drive.state is State.OPERATION_ENABLED
    drive.quick_stop()
    assert drive.state is State.QUICK_STOP_ACTIVE
    drive.disable()
    assert drive.state is State.SWITCH_ON_DISABLED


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
    rpdos = [msg for msg in sent if msg.arbitration_id == 0x201]
    assert len(rpdos) >= 100 and bytes(rpdos[-1].data)[:2] == b"\x0f\x00"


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


def test_homing_on_the_current_position(single):
    drive, _, clock, _ = single
    drive.home(37, 10.0, 1.0, 100.0, timeout_s=0.5, step=clock.step)
    assert drive.mode is Mode.HMM and drive.position_rad == pytest.approx(0.0, abs=1e-3)


def test_emcy_fault_raises_with_its_epos4_name_until_reset(lockstep_bench):
    fault = faults.FaultInjection(faults.FaultKind.DRIVE_FAULT, NODE_ID, at_s=0.02,
                                  emcy_code=0x8611)
    _, network, clock = lockstep_bench([sim_epos.VirtualEpos4(NODE_ID, 0)],
                                       free_motor.FreeMotorPlant([free_motor.FreeMotorParams()]),
                                       faults=[fault])
    drive = EposDrive(network, NODE_ID, load_od(EPOS4_EDS_PATH, NODE_ID), UNITS, LIMITS, CONFIG)
    drive.configure()
    clock.add(drive)
    drive.set_mode(Mode.CST)
    drive.enable()
    with pytest.raises(DeviceFaultError, match=r"node 1: device fault 0x8611 \(Following error\)"):
        clock.run(50, lambda: drive.set_target_torque(0.001))
    with pytest.raises(DeviceFaultError):
        drive.enable()
    assert drive.state is State.FAULT
    drive.fault_reset()
    drive.enable()
    assert drive.state is State.OPERATION_ENABLED


def test_missing_node_is_reported_with_the_time_waited(lockstep_bench):
    _, network, _ = lockstep_bench([sim_epos.VirtualEpos4(NODE_ID, 0)],
                                   free_motor.FreeMotorPlant([free_motor.FreeMotorParams()]))
    drive = EposDrive(network, 7, load_od(EPOS4_EDS_PATH, 7), UNITS, LIMITS, CONFIG)
    with pytest.raises(NodeMissingError, match=r"node 7 missing: .* within 0\.3"):
        drive.configure()


def test_device_abort_carries_code_meaning_and_object(single):
    drive, _, _, _ = single
    with pytest.raises(SdoAbortError, match=r"node 1: SDO abort 0x06090030 \(value range of "
                                            r"parameter exceeded\) at 0x6098:00$"):
        drive.sdo.write(0x6098, 0, 99)  # a homing method the drive does not know


def test_heartbeat_loss_is_detected_on_simulated_time(lockstep_bench):
    stop = faults.FaultInjection(faults.FaultKind.HEARTBEAT_STOP, NODE_ID, at_s=0.1)
    _, network, clock = lockstep_bench([sim_epos.VirtualEpos4(NODE_ID, 0)],
                                       free_motor.FreeMotorPlant([free_motor.FreeMotorParams()]),
                                       faults=[stop])
    drive = EposDrive(network, NODE_ID, load_od(EPOS4_EDS_PATH, NODE_ID), UNITS, LIMITS, CONFIG)
    drive.configure()
    clock.add(drive)
    clock.run(300)
    drive.check()
    clock.run(200)
    with pytest.raises(HeartbeatLostError, match="node 1: heartbeat lost"):
        drive.check()


def test_silent_node_times_out_its_sdo(lockstep_bench):
    silent = faults.FaultInjection(faults.FaultKind.SILENT, NODE_ID, at_s=0.005)
    _, network, clock = lockstep_bench([sim_epos.VirtualEpos4(NODE_ID, 0)],
                                       free_motor.FreeMotorPlant([free_motor.FreeMotorParams()]),
                                       faults=[silent])
    drive = EposDrive(network, NODE_ID, load_od(EPOS4_EDS_PATH, NODE_ID), UNITS, LIMITS, CONFIG)
    drive.configure()
    clock.add(drive)
    clock.run(5)
    with pytest.raises(BusTimeout):
        clock.step()
    with pytest.raises(BusTimeout, match="node 1 to answer SDO at 0x6041:00"):
        drive.enable()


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


finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
outside_torque = st.one_of(finite.filter(lambda x: abs(x) > LIMITS.torque_nm),
                           st.just(math.nan), st.just(math.inf))
outside_velocity = st.one_of(finite.filter(lambda x: abs(x) > LIMITS.velocity_rad_s),
                             st.just(math.nan), st.just(-math.inf))
outside_position = st.one_of(finite.filter(lambda x: not -50.0 <= x <= 50.0),
                             st.just(math.nan))


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(torque=outside_torque, velocity=outside_velocity, position=outside_position)
def test_set_points_outside_the_limits_never_reach_the_bus(single, torque, velocity, position):
    drive, _, _, sent = single
    before = len(sent)
    for call, value in ((drive.set_target_torque, torque), (drive.set_target_velocity, velocity),
                        (drive.set_target_position, position), (drive.move_to, position),
                        (drive.start_move, position)):
        with pytest.raises(SafetyLimitError, match="command refused before the bus"):
            call(value)
    with pytest.raises(SafetyLimitError, match="profile velocity"):
        drive.move_to(1.0, velocity)
    with pytest.raises(SafetyLimitError, match="homing switch search speed"):
        drive.home(37, velocity, 1.0, 100.0)
    assert len(sent) == before


def test_csp_step_faster_than_the_velocity_limit_is_refused(single):
    drive, _, clock, sent = single
    drive.set_mode(Mode.CSP)
    drive.enable()
    clock.step()
    before = len(sent)
    with pytest.raises(SafetyLimitError, match="CSP set-point step speed 1000 rad/s exceeds"):
        drive.set_target_position(drive.position_rad + 1.0)  # 1 rad in 1 ms
    assert len(sent) == before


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
    assert 0x1006 not in od and 0x6072 not in od
    drive = EposDrive(network, NODE_ID, od, UNITS, LIMITS, CONFIG)
    drive.configure()
    clock.add(drive)
    store = sim.device(NODE_ID).node.store
    assert (store.get(0x60C2, 1), store.get(0x60C2, 2)) == (1, -3)  # 1 ms, as 0x1006 is absent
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
    drives = [EposDrive(network, n, load_od(EPOS4_EDS_PATH, n), UNITS, LIMITS, CONFIG)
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
