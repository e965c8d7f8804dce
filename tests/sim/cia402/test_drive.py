"""The simulated CiA 402 drive: states, modes, limits, faults, quick stop, homing, profiles.

The behaviour CiA 402 defines runs on the plain CiA 402 drive and on the EPOS4 built on it
(`drive_class`). A raw master writes objects by SDO (acting at once) and sends SYNC; the drive
sits on a free motor (J = 1e-5 kg m^2) of its shipped EDS (4096 increments/rev, 0.5 N m
rated: 500 mN m in the plain EDS, 500 000 micro-N m in the EPOS4 one). What only the plain
drive does is at the end.
"""

from __future__ import annotations

import math

import pytest

from protocols.cia402 import Mode, State
from protocols.nmt import NmtCommand
from protocols.objects import (
    EPOS4_CURRENT_THRESHOLD_HOMING,
    EPOS4_HOME_OFFSET_MOVE_DISTANCE,
    EPOS4_HOME_POSITION,
    EPOS4_MOTOR_DATA,
)
from protocols.od import CIA402_EDS_PATH
from protocols.sdo import SdoAbortCode
from protocols.units import DriveUnits
from sim.cia402.drive import VirtualCia402Drive
from sim.epos.drive import VirtualEpos4
from sim.plants.free_motor import FreeMotorParams, FreeMotorPlant

NODE = 1
UNITS = DriveUnits(4096, 500_000)


@pytest.fixture(params=[VirtualCia402Drive, VirtualEpos4], ids=["cia402", "epos4"])
def drive_class(request) -> type[VirtualCia402Drive]:
    return request.param


def _bench(make_bench, drive: VirtualCia402Drive, **params):
    """Raw master on `drive`, started, over a free motor with `params`."""
    raw = make_bench([drive], FreeMotorPlant([FreeMotorParams(**params)]))
    raw.nmt(NmtCommand.START, NODE)
    return raw


@pytest.fixture
def raw(make_bench, drive_class):
    return _bench(make_bench, drive_class(NODE, "motor1"))


@pytest.fixture
def plain(make_bench):
    """Raw master on the plain CiA 402 drive."""
    return _bench(make_bench, VirtualCia402Drive(NODE, "motor1"))


def test_state_machine_acts_on_each_sdo_write_at_once(raw):
    assert raw.read(NODE, 0x6041) == 0x0240
    for controlword, state, word in ((0x06, State.READY_TO_SWITCH_ON, 0x0221),
                                     (0x07, State.SWITCHED_ON, 0x0223),
                                     (0x0F, State.OPERATION_ENABLED, None),
                                     (0x07, State.SWITCHED_ON, 0x0223),
                                     (0x00, State.SWITCH_ON_DISABLED, 0x0240)):
        raw.write(NODE, 0x6040, 0, controlword, 2)
        assert raw.drive_state(NODE) is state
        assert word is None or raw.read(NODE, 0x6041) == word


def test_modes_display_and_supported_modes(raw):
    assert raw.read(NODE, 0x6502) == 0x3A5
    for mode in (Mode.CST, Mode.CSV, Mode.CSP, Mode.PPM, Mode.PVM, Mode.HMM):
        raw.write(NODE, 0x6060, 0, mode, 1)
        assert raw.read(NODE, 0x6061) == mode
    assert raw.abort_code(raw.write, NODE, 0x6060, 0, 2, 1) == SdoAbortCode.VALUE_RANGE_EXCEEDED
    assert raw.read(NODE, 0x6061) == Mode.HMM


def test_a_disabled_drive_applies_no_torque(raw):
    raw.write(NODE, 0x6060, 0, Mode.CST, 1)
    raw.write(NODE, 0x6071, 0, 500, 2, signed=True)
    for controlword in (0x06, 0x07):
        raw.write(NODE, 0x6040, 0, controlword, 2)
    raw.sync(50)
    assert raw.sim.plant.axis_velocity_rad_s(0) == 0.0 and raw.read(NODE, 0x6077) == 0


def test_cst_torque_is_limited_by_max_torque(raw):
    raw.enable(NODE, Mode.CST)
    raw.write(NODE, 0x6071, 0, 20, 2, signed=True)  # 10 mN m
    raw.sync(20)
    assert raw.read(NODE, 0x6077, signed=True) == 20
    raw.write(NODE, 0x6072, 0, 10, 2)
    raw.sync(5)
    assert raw.read(NODE, 0x6077, signed=True) == 10
    assert raw.read(NODE, 0x6041) & 0x0800  # internal limit active
    # J dv/dt = tau - 1 mN m Coulomb friction (viscous negligible), J = 1e-5 kg m^2:
    # 20 ms at 10 mN m, then 5 ms at 5 mN m: 18 + 2 rad/s
    velocity_rpm = raw.read(NODE, 0x606C, signed=True)
    assert UNITS.rpm_to_rad_s(velocity_rpm) == pytest.approx(20.0, rel=0.03)


def test_csv_reaches_its_velocity_and_reports_it_in_rpm(raw):
    raw.enable(NODE, Mode.CSV)
    raw.write(NODE, 0x60FF, 0, 3000, 4, signed=True)
    raw.sync(300)
    assert raw.read(NODE, 0x606C, signed=True) == pytest.approx(3000, abs=15)


def test_csp_follows_a_ramp_and_faults_on_a_following_error(raw):
    drive = raw.sim.device(NODE)
    raw.enable(NODE, Mode.CSP)
    for k in range(1, 201):
        drive.node.store.set(0x607A, 0, 40 * k)  # 40 increments per ms: 58.6 rpm
        raw.sync()
    raw.sync(100)
    assert raw.read(NODE, 0x6064, signed=True) == pytest.approx(8000, abs=5)
    raw.write(NODE, 0x6065, 0, 500, 4)
    drive.node.store.set(0x607A, 0, 20000)
    raw.sync(3)
    assert raw.drive_state(NODE) is State.FAULT and raw.read(NODE, 0x603F) == 0x8611
    assert raw.emcy_codes(NODE) == [0x8611] and raw.read(NODE, 0x1001) & 0x01


@pytest.mark.parametrize(("option", "final"), [(6, State.QUICK_STOP_ACTIVE),
                                               (2, State.SWITCH_ON_DISABLED)])
def test_quick_stop_brakes_with_6085(raw, option, final):
    raw.write(NODE, 0x605A, 0, option, 2, signed=True)
    raw.write(NODE, 0x6085, 0, 20000, 4)  # rpm/s
    raw.enable(NODE, Mode.CSV)
    raw.write(NODE, 0x60FF, 0, 2000, 4, signed=True)
    raw.sync(300)
    raw.write(NODE, 0x6040, 0, 0x0B, 2)  # quick stop
    assert raw.drive_state(NODE) is State.QUICK_STOP_ACTIVE
    raw.sync(95)  # 2000 rpm at 20000 rpm/s: 100 ms
    assert raw.drive_state(NODE) is State.QUICK_STOP_ACTIVE
    assert 0 < raw.read(NODE, 0x606C, signed=True) < 200
    raw.sync(15)
    assert raw.drive_state(NODE) is final
    assert abs(raw.read(NODE, 0x606C, signed=True)) < 10
    if final is State.QUICK_STOP_ACTIVE:
        assert raw.read(NODE, 0x6041) & 0x0400  # target reached: standing still


def test_homing_on_the_current_position(raw):
    raw.enable(NODE, Mode.CST)
    raw.write(NODE, 0x6071, 0, 10, 2, signed=True)
    raw.sync(50)
    raw.write(NODE, 0x6071, 0, 0, 2, signed=True)
    assert raw.read(NODE, 0x6064, signed=True) > 100
    raw.write(NODE, 0x6098, 0, 37, 1)
    raw.write(NODE, 0x6060, 0, Mode.HMM, 1)
    assert raw.read(NODE, 0x6041) & 0x1400 == 0x0400  # not started
    raw.write(NODE, 0x6040, 0, 0x1F, 2)
    assert raw.read(NODE, 0x6041) & 0x1400 == 0x1400  # homing attained, target reached
    raw.sync()
    assert abs(raw.read(NODE, 0x6064, signed=True)) < 10
    assert raw.abort_code(raw.write, NODE, 0x6098, 0, 1, 1) == SdoAbortCode.VALUE_RANGE_EXCEEDED


def test_ppm_trapezoid_reaches_its_target_with_the_setpoint_handshake(raw):
    raw.write(NODE, 0x6081, 0, 600, 4)  # rpm: 62.8 rad/s
    raw.write(NODE, 0x6083, 0, 6000, 4)  # rpm/s: 628 rad/s^2
    raw.write(NODE, 0x6084, 0, 6000, 4)
    raw.enable(NODE, Mode.PPM)
    target = 10 * 4096  # 10 revolutions: 62.8 rad
    raw.write(NODE, 0x607A, 0, target, 4, signed=True)
    raw.write(NODE, 0x6040, 0, 0x1F, 2)
    assert raw.read(NODE, 0x6041) & 0x1400 == 0x1000  # acknowledged, moving
    raw.write(NODE, 0x6040, 0, 0x0F, 2)
    assert raw.read(NODE, 0x6041) & 0x1000 == 0
    cycles = 0
    while not raw.read(NODE, 0x6041) & 0x0400:
        raw.sync()
        cycles += 1
        assert cycles < 3000, "target not reached"
    # trapezoid: 0.1 s ramp up and down, 62.8 rad at 62.8 rad/s: 1.1 s in all
    assert cycles == pytest.approx(1100, abs=5)
    raw.sync(50)
    assert raw.read(NODE, 0x6064, signed=True) == pytest.approx(target, abs=10)
    raw.write(NODE, 0x607A, 0, -4096, 4, signed=True)
    raw.write(NODE, 0x6040, 0, 0x5F, 2)  # relative move
    raw.write(NODE, 0x6040, 0, 0x0F, 2)
    raw.sync(600)
    assert raw.read(NODE, 0x6064, signed=True) == pytest.approx(target - 4096, abs=10)


def _ppm_setpoint(raw, target: int, controlword: int = 0x1F) -> None:
    raw.write(NODE, 0x607A, 0, target, 4, signed=True)
    raw.write(NODE, 0x6040, 0, controlword, 2)
    raw.write(NODE, 0x6040, 0, 0x0F | controlword & 0x100, 2)


def _position(raw) -> int:
    return raw.read(NODE, 0x6064, signed=True)


def test_ppm_buffers_a_setpoint_or_changes_at_once(raw):
    # EDS defaults 1000 rpm, 10000 rpm/s: 68267 increments/s after a 0.1 s ramp
    raw.enable(NODE, Mode.PPM)
    _ppm_setpoint(raw, 20_000)  # about 0.39 s
    raw.sync(50)
    _ppm_setpoint(raw, 10_000)  # buffered: the first move completes first
    raw.sync(335)
    assert _position(raw) > 19_500
    raw.sync(400)
    assert _position(raw) == pytest.approx(10_000, abs=10)
    _ppm_setpoint(raw, 40_000)
    raw.sync(50)
    _ppm_setpoint(raw, 0, controlword=0x3F)  # change set immediately
    peak = 0
    for _ in range(100):
        raw.sync()
        peak = max(peak, _position(raw))
    assert peak < 15_000  # turned back well before 40 000
    raw.sync(500)
    assert _position(raw) == pytest.approx(0, abs=10)


def test_ppm_halt_brakes_and_release_resumes(raw):
    raw.enable(NODE, Mode.PPM)
    _ppm_setpoint(raw, 40_000)  # about 0.69 s
    raw.sync(100)
    raw.write(NODE, 0x6040, 0, 0x10F, 2)  # halt: 0.1 s to stand still
    raw.sync(150)
    halted = _position(raw)
    assert raw.read(NODE, 0x6041) & 0x0400 and 0 < halted < 40_000
    assert abs(raw.read(NODE, 0x606C, signed=True)) < 5
    raw.sync(50)
    assert _position(raw) == halted
    raw.write(NODE, 0x6040, 0, 0x0F, 2)
    raw.sync(700)
    assert _position(raw) == pytest.approx(40_000, abs=10)


def test_pvm_ramps_to_its_velocity(raw):
    raw.write(NODE, 0x6083, 0, 10000, 4)
    raw.enable(NODE, Mode.PVM)
    raw.write(NODE, 0x60FF, 0, 1000, 4, signed=True)
    raw.sync(50)
    assert raw.read(NODE, 0x606C, signed=True) == pytest.approx(500, abs=30)
    raw.sync(100)
    assert raw.read(NODE, 0x6041) & 0x0400
    assert raw.read(NODE, 0x606C, signed=True) == pytest.approx(1000, abs=10)


def test_reset_node_disables_the_drive_and_restarts_counting(raw):
    drive = raw.sim.device(NODE)
    raw.enable(NODE, Mode.CSV)
    raw.write(NODE, 0x60FF, 0, 600, 4, signed=True)
    raw.sync(200)
    raw.nmt(NmtCommand.RESET_NODE, NODE)
    assert raw.drive_state(NODE) is State.SWITCH_ON_DISABLED
    assert raw.read(NODE, 0x6060) == 1 and raw.read(NODE, 0x60FF) == 0
    assert abs(raw.read(NODE, 0x6064, signed=True)) < 5
    raw.sync(5)
    assert drive.torque_nm(1e-4) == 0.0


def test_position_actual_wraps_round_the_integer32_range(raw):
    raw.sim.plant.set_state(0, 2.0 * math.pi * (2**31 + 100) / 4096)
    raw.sync()
    assert raw.read(NODE, 0x6064, signed=True) == -(2**31) + 100


# --- the plain CiA 402 drive ----------------------------------------------------------------

def test_the_plain_drive_has_no_vendor_objects(plain):
    store = plain.sim.device(NODE).node.store
    assert not any(store.has(index) or store.has(index, 1)
                   for index in range(0x2000, 0x6000))  # the manufacturer-specific area
    for index in (EPOS4_MOTOR_DATA, EPOS4_HOME_POSITION, EPOS4_HOME_OFFSET_MOVE_DISTANCE,
                  EPOS4_CURRENT_THRESHOLD_HOMING):
        assert plain.abort_code(plain.upload, NODE, index, 0) \
            == SdoAbortCode.OBJECT_DOES_NOT_EXIST
    assert plain.read(NODE, 0x1018, 1) == 0  # no vendor-ID
    assert plain.upload(NODE, 0x1008) == b"CiA 402 servo drive"
    assert plain.read(NODE, 0x605A, signed=True) == 2  # the CiA 402 default
    assert plain.abort_code(plain.write, NODE, 0x6098, 0, -3 & 0xFF, 1) \
        == SdoAbortCode.VALUE_RANGE_EXCEEDED  # no current-threshold homing


def test_rated_torque_is_in_milli_nm_and_scales_the_per_mille_torques(make_bench):
    raw = _bench(make_bench, VirtualCia402Drive(NODE, "motor1", rated_torque_nm=0.3))
    assert raw.read(NODE, 0x6076) == 300  # mN m
    raw.enable(NODE, Mode.CST)
    raw.write(NODE, 0x6071, 0, 100, 2, signed=True)  # 10 % of 0.3 N m
    raw.sync(20)
    assert raw.read(NODE, 0x6077, signed=True) == 100
    assert raw.sim.plant.read_sensor("motor1_torque_nm") == pytest.approx(0.03, rel=1e-6)
    raw.write(NODE, 0x6076, 0, 600, 4)
    raw.sync(20)
    assert raw.sim.plant.read_sensor("motor1_torque_nm") == pytest.approx(0.06, rel=1e-6)


def test_targets_beyond_the_software_limits_are_limited_to_them(plain):
    drive = plain.sim.device(NODE)
    plain.write(NODE, 0x607D, 1, -1000, 4, signed=True)
    plain.write(NODE, 0x607D, 2, 1000, 4, signed=True)
    plain.enable(NODE, Mode.CSP)
    drive.node.store.set(0x607A, 0, 1100)
    plain.sync(100)
    assert plain.drive_state(NODE) is State.OPERATION_ENABLED
    assert plain.read(NODE, 0x6064, signed=True) == pytest.approx(1000, abs=2)
    plain.enable(NODE, Mode.PPM)
    plain.write(NODE, 0x607A, 0, -2000, 4, signed=True)
    plain.write(NODE, 0x6040, 0, 0x1F, 2)
    plain.write(NODE, 0x6040, 0, 0x0F, 2)
    plain.sync(200)
    assert plain.drive_state(NODE) is State.OPERATION_ENABLED
    assert plain.read(NODE, 0x6064, signed=True) == pytest.approx(-1000, abs=10)
    assert plain.emcy_codes(NODE) == []


def test_homing_on_the_current_position_sets_the_home_offset(plain):
    plain.write(NODE, 0x607C, 0, 1234, 4, signed=True)
    plain.write(NODE, 0x6098, 0, 37, 1)
    plain.enable(NODE, Mode.HMM)
    plain.write(NODE, 0x6040, 0, 0x1F, 2)
    assert plain.read(NODE, 0x6041) & 0x1400 == 0x1400
    plain.sync()
    assert plain.read(NODE, 0x6064, signed=True) == pytest.approx(1234, abs=2)


def test_without_max_torque_the_limit_is_twice_the_rated_torque(make_bench, tmp_path):
    eds = CIA402_EDS_PATH.read_text()
    start = eds.index("[6072]")  # the section up to the next object goes
    path = tmp_path / "no_6072.eds"
    path.write_text(eds[:start] + eds[eds.index("[6076]", start):])
    drive = VirtualCia402Drive(NODE, "motor1", od_path=path)
    _bench(make_bench, drive)
    assert not drive.node.store.has(0x6072)
    assert drive.loops.limit_nm == pytest.approx(1.0)


@pytest.mark.parametrize(("option", "final"), [(3, State.SWITCH_ON_DISABLED),
                                               (2, State.SWITCH_ON_DISABLED),
                                               (1, State.FAULT)])
def test_a_lost_master_heartbeat_stops_the_drive_by_itself(raw, option, final):
    """0x1016: master 127, 50 ms; 0x6007 says what the drive does; 0x605A = 2 ends a quick
    stop disabled. The drive stops on its own time base (the SYNCs), with EMCY 0x8130."""
    raw.write(NODE, 0x1016, 1, 127 << 16 | 50, 4)
    raw.write(NODE, 0x6007, 0, option, 2, signed=True)
    raw.write(NODE, 0x605A, 0, 2, 2, signed=True)
    raw.enable(NODE, Mode.CSV)
    raw.write(NODE, 0x60FF, 0, 600, 4, signed=True)
    raw.sync(100)  # no heartbeat yet: nothing is monitored
    assert raw.drive_state(NODE) is State.OPERATION_ENABLED
    raw.exchange(0x77F, b"\x05")  # the master's heartbeat: monitoring starts
    raw.sync(50)
    assert raw.drive_state(NODE) is State.OPERATION_ENABLED and raw.emcy_codes(NODE) == []
    raw.sync(2)  # 52 ms since the heartbeat: lost
    assert raw.emcy_codes(NODE) == [0x8130]
    if option == 3:
        assert raw.drive_state(NODE) is State.QUICK_STOP_ACTIVE
    raw.sync(200)
    assert raw.drive_state(NODE) is final
    if option == 3:  # braked to rest on the quick-stop ramp (2 and 1 switch the power off)
        assert abs(raw.read(NODE, 0x606C, signed=True)) < 10


def test_nmt_stop_makes_the_drive_perform_its_abort_connection_reaction(raw):
    raw.write(NODE, 0x6007, 0, 3, 2, signed=True)
    raw.enable(NODE, Mode.CSV)
    raw.write(NODE, 0x60FF, 0, 600, 4, signed=True)
    raw.nmt(NmtCommand.START, NODE)
    raw.sync(100)
    raw.nmt(NmtCommand.STOP, NODE)
    raw.sync(200)
    raw.nmt(NmtCommand.PRE_OPERATIONAL, NODE)
    assert raw.drive_state(NODE) in (State.QUICK_STOP_ACTIVE, State.SWITCH_ON_DISABLED)
    assert abs(raw.read(NODE, 0x606C, signed=True)) < 10


class _SwitchedMotor(FreeMotorPlant):
    """A free motor with a home switch active below `edge_rad` (sensor motor1_home_switch)."""

    def __init__(self, start_rad: float, edge_rad: float) -> None:
        super().__init__([FreeMotorParams()])
        self.set_state(0, start_rad)
        self.edge_rad = edge_rad

    @property
    def sensor_names(self) -> tuple[str, ...]:
        return (*super().sensor_names, "motor1_home_switch")

    def read_sensor(self, name: str) -> float:
        if name == "motor1_home_switch":
            return float(self.axis_position_rad(0) < self.edge_rad)
        return super().read_sensor(name)


@pytest.mark.parametrize("start_rad", [3.0, -2.0], ids=["switch-inactive", "switch-active"])
def test_homing_on_a_home_switch_finds_its_edge_from_either_side(make_bench, drive_class,
                                                                  start_rad):
    """Method 21 (negative switch, final approach positive): home is where the switch goes
    inactive moving positive, wherever the drive powered up; its position there is the home
    offset 0x607C (the EPOS4's home position 0x30B0)."""
    edge_rad, home_increments = 0.5, 1000
    plant = _SwitchedMotor(start_rad, edge_rad)
    raw = make_bench([drive_class(NODE, "motor1", home_switch_sensor="motor1_home_switch")],
                     plant)
    raw.nmt(NmtCommand.START, NODE)
    assert raw.read(NODE, 0x6064, signed=True) == 0  # incremental: 0 wherever it is
    home = EPOS4_HOME_POSITION if drive_class is VirtualEpos4 else 0x607C
    raw.write(NODE, home, 0, home_increments, 4, signed=True)
    raw.write(NODE, 0x6098, 0, 21, 1)
    raw.write(NODE, 0x6099, 1, 300, 4)  # rpm: switch search
    raw.write(NODE, 0x6099, 2, 30, 4)  # rpm: zero search
    raw.write(NODE, 0x609A, 0, 3000, 4)  # rpm/s
    raw.enable(NODE, Mode.HMM)
    raw.write(NODE, 0x6040, 0, 0x1F, 2)  # homing start
    for _ in range(3000):
        raw.sync()
        if raw.read(NODE, 0x6041) & 0x1400 == 0x1400:
            break
    assert raw.read(NODE, 0x6041) & 0x3400 == 0x1400  # attained, target reached, no error
    raw.sync(100)
    edge_error_rad = plant.axis_position_rad(0) - edge_rad
    assert abs(edge_error_rad) < 0.01  # held at the edge
    position = raw.read(NODE, 0x6064, signed=True)
    assert position == pytest.approx(home_increments + edge_error_rad * 4096 / (2 * math.pi),
                                     abs=2)


def test_a_home_switch_method_without_a_switch_is_a_homing_error(raw):
    raw.write(NODE, 0x6098, 0, 21, 1)
    raw.enable(NODE, Mode.HMM)
    raw.write(NODE, 0x6040, 0, 0x1F, 2)
    raw.sync()
    assert raw.read(NODE, 0x6041) & 0x2000  # homing error
