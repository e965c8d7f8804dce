"""Cia402Drive: the vendor-neutral drive, end to end (state machine, faults, timeouts,
limits, homing, motion) and its own device units.

Each end-to-end test runs both drivers, each against its own simulated device: the plain
CiA 402 drive on the plain simulated CiA 402 drive (sim.cia402, its EDS with 0x6076 in mN m),
the Epos4Drive on the simulated EPOS4.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import sim.cia402.drive as sim_cia402
import sim.epos.drive as sim_epos
import sim.faults as faults
import sim.plants.free_motor as free_motor
from drivers.cia402 import CIA402_HOMING_METHODS, Cia402Drive, quick_stop_done
from drivers.drive_config import DriveConfig, Feedback
from drivers.drive_limits import DriveLimits
from drivers.epos import Epos4Drive
from drivers.errors import (
    BusTimeout,
    DeviceFaultError,
    HeartbeatLostError,
    NodeMissingError,
    NotReceivedError,
    SafetyLimitError,
)
from drivers.network import MasterNetwork
from protocols.cia402 import Mode, State, Statusword, statusword_for
from protocols.nmt import NmtState
from protocols.objects import (
    COMMUNICATION_CYCLE_PERIOD,
    HOMING_METHOD,
    MAX_MOTOR_SPEED,
    MAX_PROFILE_VELOCITY,
    MAX_TORQUE,
    MOTOR_RATED_TORQUE,
    PRODUCER_HEARTBEAT_TIME,
    PROFILE_ACCELERATION,
    PROFILE_VELOCITY,
    RPDO_COMMUNICATION,
    RPDO_MAPPING,
    TPDO_COMMUNICATION,
    TPDO_MAPPING,
)
from protocols.od import CIA402_EDS_PATH, EPOS4_EDS_PATH, load_od
from protocols.units import DriveUnits

NODE_ID = 1
UNITS = DriveUnits(increments_per_rev=4096, rated_torque_uNm=500_000)
LIMITS = DriveLimits(position_rad=(-50.0, 50.0), velocity_rad_s=200.0, torque_nm=0.5)
DEVICES = {Cia402Drive: (sim_cia402.VirtualCia402Drive, CIA402_EDS_PATH),
           Epos4Drive: (sim_epos.VirtualEpos4, EPOS4_EDS_PATH)}
"""Driver class -> (its simulated device class, the EDS both load)."""
CONFIG = DriveConfig(boot_timeout_s=0.3, sdo_timeout_s=0.1)
KINDS = pytest.mark.parametrize("kind", [Cia402Drive, Epos4Drive], ids=["cia402", "epos4"])


def make_drive(kind: type[Cia402Drive], network: MasterNetwork, node_id: int = NODE_ID
               ) -> Cia402Drive:
    return kind(network, node_id, load_od(DEVICES[kind][1], node_id), UNITS, LIMITS, CONFIG)


def free_motor_bench(lockstep_bench, kind, *, on_frame=None, fault=None):
    return lockstep_bench([DEVICES[kind][0](NODE_ID, 0)],
                          free_motor.FreeMotorPlant([free_motor.FreeMotorParams()]),
                          on_frame=on_frame, faults=[] if fault is None else [fault])


@pytest.fixture
def single(lockstep_bench, request):
    """A configured drive of kind `request.param` on a free motor:
    (drive, sim, lockstep, transmitted frames)."""
    sent = []
    sim, network, clock = free_motor_bench(
        lockstep_bench, request.param, on_frame=lambda msg, tx: sent.append(msg) if tx else None)
    drive = make_drive(request.param, network)
    drive.configure()
    clock.add(drive)
    return drive, sim, clock, sent


SINGLE = pytest.mark.parametrize("single", [Cia402Drive, Epos4Drive], ids=["cia402", "epos4"],
                                 indirect=True)


@SINGLE
def test_configure_writes_cycle_heartbeat_and_pdo_mapping(single):
    drive, sim, clock, _ = single
    store = sim.device(NODE_ID).node.store
    assert store.get(COMMUNICATION_CYCLE_PERIOD) == 1000
    assert store.get(PRODUCER_HEARTBEAT_TIME) == 100
    assert [store.get(TPDO_MAPPING, sub) for sub in range(3)] == [2, 0x60410010, 0x60640020]
    assert [store.get(TPDO_MAPPING + 1, sub) for sub in range(3)] == [2, 0x606C0020,
                                                                      0x60770010]
    # one RPDO per cyclic mode, carrying its set-point alone: CST, CSP, CSV
    assert [[store.get(RPDO_MAPPING + n, sub) for sub in range(2)] for n in range(3)] == [
        [1, 0x60710010], [1, 0x607A0020], [1, 0x60FF0020]]
    assert store.get(TPDO_COMMUNICATION, 2) == 1
    assert store.get(TPDO_COMMUNICATION, 1) & 0x7FF == 0x181
    assert store.get(TPDO_COMMUNICATION + 2, 1) >> 31 == 1
    assert store.get(RPDO_COMMUNICATION + 3, 1) >> 31 == 1
    assert store.get(RPDO_COMMUNICATION, 2) == 255
    assert drive.expected_tpdo_cob_ids == (0x181, 0x281)
    clock.step()
    assert drive.fresh and drive.state is State.SWITCH_ON_DISABLED
    assert sim.device(NODE_ID).node.state is NmtState.OPERATIONAL


@SINGLE
def test_enable_disable_and_quick_stop(single):
    drive, _, clock, _ = single
    drive.enable()
    clock.step()
    assert drive.state is State.OPERATION_ENABLED
    drive.quick_stop()
    assert drive.state is State.QUICK_STOP_ACTIVE
    drive.disable()
    assert drive.state is State.SWITCH_ON_DISABLED


@SINGLE
def test_homing_on_the_current_position(single):
    drive, _, clock, _ = single
    drive.home(37, 10.0, 1.0, 100.0, timeout_s=0.5, step=clock.step)
    assert drive.mode is Mode.HMM and drive.position_rad == pytest.approx(0.0, abs=1e-3)


@KINDS
def test_emcy_fault_raises_with_its_epos4_name_until_reset(lockstep_bench, kind):
    fault = faults.FaultInjection(faults.FaultKind.DRIVE_FAULT, NODE_ID, at_s=0.02,
                                  emcy_code=0x8611)
    _, network, clock = free_motor_bench(lockstep_bench, kind, fault=fault)
    drive = make_drive(kind, network)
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


@KINDS
def test_missing_node_is_reported_with_the_time_waited(lockstep_bench, kind):
    _, network, _ = free_motor_bench(lockstep_bench, kind)
    drive = make_drive(kind, network, 7)
    with pytest.raises(NodeMissingError, match=r"node 7 missing: .* within 0\.3"):
        drive.configure()


@KINDS
def test_heartbeat_loss_is_detected_on_simulated_time(lockstep_bench, kind):
    stop = faults.FaultInjection(faults.FaultKind.HEARTBEAT_STOP, NODE_ID, at_s=0.1)
    _, network, clock = free_motor_bench(lockstep_bench, kind, fault=stop)
    drive = make_drive(kind, network)
    drive.configure()
    clock.add(drive)
    clock.run(300)
    drive.check()
    clock.run(200)
    with pytest.raises(HeartbeatLostError, match="node 1: heartbeat lost"):
        drive.check()


@KINDS
def test_silent_node_times_out_its_sdo(lockstep_bench, kind):
    silent = faults.FaultInjection(faults.FaultKind.SILENT, NODE_ID, at_s=0.005)
    _, network, clock = free_motor_bench(lockstep_bench, kind, fault=silent)
    drive = make_drive(kind, network)
    drive.configure()
    clock.add(drive)
    clock.run(5)
    with pytest.raises(BusTimeout):
        clock.step()
    with pytest.raises(BusTimeout, match="node 1 to answer SDO at 0x6041:00"):
        drive.enable()


@SINGLE
def test_safe_stop_of_a_drive_at_rest_leaves_it_disabled_and_never_raises(single):
    drive, sim, clock, _ = single
    drive.set_mode(Mode.CSP)
    drive.enable()
    clock.run(5)
    drive.safe_stop(step=clock.step)
    assert drive.state is State.SWITCH_ON_DISABLED
    sim.device(NODE_ID).node.silent = True
    sim._rebuild_routes()
    drive.safe_stop()  # nobody answers: logs, does not raise


finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
largest_velocity = LIMITS.velocity_rad_s
outside_torque = st.one_of(finite.filter(lambda x: abs(x) > 0.5), st.just(math.nan),
                           st.just(math.inf))
outside_velocity = st.one_of(finite.filter(lambda x: abs(x) > largest_velocity),
                             st.just(math.nan), st.just(-math.inf))
outside_position = st.one_of(finite.filter(lambda x: not -50.0 <= x <= 50.0),
                             st.just(math.nan))


@SINGLE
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


@SINGLE
def test_csp_step_faster_than_the_velocity_limit_is_refused(single):
    drive, _, clock, sent = single
    drive.set_mode(Mode.CSP)
    drive.enable()
    clock.step()
    before = len(sent)
    limit = drive.limits.velocity_rad_s
    with pytest.raises(SafetyLimitError, match=rf"CSP set-point step speed 1000 rad/s exceeds "
                                               rf"the safety limit ±{limit:g} rad/s"):
        drive.set_target_position(drive.position_rad + 1.0)  # 1 rad in 1 ms
    assert len(sent) == before


@SINGLE
def test_a_homing_method_the_drive_does_not_know_is_refused_before_the_bus(single):
    drive, sim, _, sent = single
    before = len(sent)
    with pytest.raises(ValueError, match="node 1: homing method 36 is not one this drive knows"):
        drive.home(36, 1.0, 1.0, 10.0)
    assert len(sent) == before
    if type(drive) is Cia402Drive:
        with pytest.raises(ValueError, match="homing method -1"):
            drive.start_homing(-1, 1.0, 1.0, 10.0)
    assert sim.device(NODE_ID).node.store.get(HOMING_METHOD) != 36


# --- the plain drive's own device units, without a device -----------------------------------
@pytest.fixture
def offline(bus_pair) -> MasterNetwork:
    """A network nobody answers on: drivers built on it send nothing until configured."""
    master_bus, _ = bus_pair
    return MasterNetwork(master_bus)


def writes_of(drive: Cia402Drive) -> dict[tuple[int, int], int]:
    return {(index, sub): value for index, sub, value in drive.configuration_writes()}


def test_rated_torque_is_written_in_millinewton_metres_and_velocities_in_rpm(offline):
    drive = make_drive(Cia402Drive, offline)
    writes = writes_of(drive)
    assert writes[(MOTOR_RATED_TORQUE, 0)] == 500  # 0.5 N m
    rpm_per_rad_s = 60.0 / (2 * math.pi)
    assert writes[(MAX_PROFILE_VELOCITY, 0)] == round(200.0 * rpm_per_rad_s)
    assert writes[(PROFILE_VELOCITY, 0)] == round(200.0 * rpm_per_rad_s)
    assert writes[(PROFILE_ACCELERATION, 0)] == round(1000.0 * rpm_per_rad_s)
    assert writes[(MAX_TORQUE, 0)] == 1000
    assert (MAX_MOTOR_SPEED, 0) not in writes


def test_velocity_tpdo_is_decoded_from_rpm(offline):
    drive = make_drive(Cia402Drive, offline)
    drive._on_tpdo2(drive.tpdos[1].pack((60, 500)), 0.0)
    assert drive.velocity_rad_s == pytest.approx(2 * math.pi)
    assert drive.torque_nm == pytest.approx(0.25)
    drive._on_tpdo1(drive.tpdos[0].pack((statusword_for(State.OPERATION_ENABLED), -2048)), 0.0)
    assert drive.state is State.OPERATION_ENABLED
    assert drive.position_rad == pytest.approx(-math.pi)


@pytest.mark.parametrize("feedback", [frozenset(), frozenset({Feedback.TORQUE})])
def test_a_run_that_reads_less_maps_less(offline, feedback):
    drive = Cia402Drive(offline, NODE_ID, load_od(CIA402_EDS_PATH, NODE_ID), UNITS, LIMITS,
                        DriveConfig(feedback=feedback))
    assert [layout.size for layout in drive.tpdos] == [6, 2][:1 + len(feedback)]
    assert drive.expected_tpdo_cob_ids == (0x181, 0x281)[:1 + len(feedback)]
    with pytest.raises(NotReceivedError, match=r"velocity actual \(not mapped: the run does not"):
        drive.velocity_rad_s  # noqa: B018 - the read is the test


def test_cia402_homing_methods_exclude_reserved_and_vendor_ones():
    assert {1, 14, 17, 30, 33, 34, 35, 37} <= CIA402_HOMING_METHODS
    assert not {-1, 0, 15, 16, 31, 32, 36, 38} & CIA402_HOMING_METHODS


@pytest.mark.parametrize(("state", "extra", "done"), [
    (State.QUICK_STOP_ACTIVE, 0, False),
    (State.QUICK_STOP_ACTIVE, Statusword.TARGET_REACHED, True),
    (State.OPERATION_ENABLED, 0, False),
    (State.SWITCH_ON_DISABLED, 0, True),  # a drive whose quick stop ends disabled
])
def test_safe_stop_waits_for_standstill_or_a_drive_that_disabled_itself(state, extra, done):
    assert quick_stop_done(statusword_for(state, extra)) is done


def test_no_actual_value_is_presented_before_the_node_sent_it(offline):
    drive = make_drive(Cia402Drive, offline)
    for value, what in (("position_rad", "position actual"),
                        ("velocity_rad_s", "velocity actual"), ("torque_nm", "torque actual"),
                        ("statusword", "statusword")):
        with pytest.raises(NotReceivedError, match=f"node 1: {what} not received yet"):
            getattr(drive, value)
