"""`bench run` end to end on the in-process simulated bench: outcomes, run folder, aborts."""

import itertools
import json
import re
import tomllib
from pathlib import Path

import can
import pyarrow.parquet as pq
import pytest

import bench.session
from bench.cli import main
from drivers.network import MasterNetwork
from procedures.drive_check import DriveCheck
from protocols.cia402 import State
from protocols.frames import DataFrame
from protocols.od import EPOS4_EDS_PATH


def run(capsys: pytest.CaptureFixture[str], out: Path, *args: str) -> tuple[int, str, dict]:
    """`bench run drive-check ARGS --out OUT`: exit code, stderr, results.json."""
    code = main(["run", "drive-check", "--out", str(out), *args])
    stdout, stderr = capsys.readouterr()
    folder = Path(stdout.split()[-1])
    return code, stderr, json.loads((folder / "results.json").read_text())


def folder_of(results: dict, out: Path) -> Path:
    return out / results["run_id"]


def test_drive_check_passes_and_leaves_a_complete_folder(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code, stderr, results = run(capsys, tmp_path)
    assert (code, stderr, results["outcome"]) == (0, "", "PASS")
    assert results["bench"] == "single-drive" and results["simulated"] is True
    following = results["measurements"]["max_following_error_rad"]
    assert following["unit"] == "rad" and following["passed"] and following["high"] == 0.05
    assert results["fits"]["motor1_cst_velocity_ramp"]["slope_stderr"] > 0
    truth = results["sim_truth"]["axes"]["motor1"]
    acceleration = results["measurements"]["cst_acceleration_rad_s2"]["value"]
    expected = (0.01 - truth["coulomb_nm"]) / truth["inertia_kg_m2"]
    assert acceleration == pytest.approx(expected, rel=0.05)
    stats = results["cycle_stats"]
    assert stats["clock"] == "lockstep" and stats["count"] > 300
    assert 0 < results["bus_load"]["load_fraction"] < 0.7
    folder = folder_of(results, tmp_path)
    config = tomllib.loads((folder / "config.toml").read_text())
    assert config["nodes"]["motor1"]["node_id"] == 1 and config["bench"]["substeps"] == 10
    signals = pq.read_table(folder / "signals.parquet")
    assert signals.num_rows > 300 and "motor1_position_rad" in signals.column_names
    assert (folder / "signals.rrd").stat().st_size > 0
    assert "measurement max_following_error_rad" in (folder / "run.log").read_text()
    assert main(["runs", "--out", str(tmp_path)]) == 0
    listed = capsys.readouterr().out
    assert results["run_id"] in listed and "PASS" in listed and "5/5 in limits" in listed


@pytest.mark.parametrize("power_on_rad", [37.5, -81.25])
def test_a_drive_powered_up_away_from_zero_passes_drive_check_from_where_it_is(
        capsys: pytest.CaptureFixture[str], tmp_path: Path, power_on_rad: float) -> None:
    code, stderr, results = run(capsys, tmp_path, "--set",
                                f"plant.power_on_position_rad={power_on_rad}")
    assert (code, stderr, results["outcome"]) == (0, "", "PASS")
    signals = pq.read_table(folder_of(results, tmp_path) / "signals.parquet").to_pydict()
    assert signals["motor1_target_position_rad"][0] == pytest.approx(power_on_rad, abs=0.01)
    assert signals["motor1_position_rad"][0] == pytest.approx(power_on_rad, abs=0.01)


def test_same_seed_gives_identical_measurements(capsys: pytest.CaptureFixture[str],
                                                tmp_path: Path) -> None:
    first = run(capsys, tmp_path, "--seed", "7")[2]
    effective = folder_of(first, tmp_path) / "config.toml"  # the effective config repeats it
    second = run(capsys, tmp_path, "--config", str(effective), "--seed", "7")[2]
    assert first["run_id"] != second["run_id"] and second["seed"] == 7
    assert first["measurements"] == second["measurements"]
    assert first["fits"] == second["fits"]


def test_trace_holds_every_frame_of_the_run(capsys: pytest.CaptureFixture[str],
                                            tmp_path: Path,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    seen = {"tx": 0, "rx": 0}

    class CountingNetwork(MasterNetwork):
        """Counts what reaches the taps: Messages, and the tuples of the direct bus."""

        def __init__(self, bus: can.BusABC, **kwargs) -> None:
            tap, data_tap = kwargs.pop("on_frame"), kwargs.pop("on_data_frame")

            def counting(msg: can.Message, is_tx: bool) -> None:
                seen["tx" if is_tx else "rx"] += 1
                tap(msg, is_tx)

            def counting_data(frame: DataFrame, is_tx: bool) -> None:
                seen["tx" if is_tx else "rx"] += 1
                data_tap(frame, is_tx)
            super().__init__(bus, on_frame=counting, on_data_frame=counting_data, **kwargs)

    monkeypatch.setattr(bench.session, "MasterNetwork", CountingNetwork)
    results = run(capsys, tmp_path)[2]
    frames = list(can.LogReader(folder_of(results, tmp_path) / "trace.asc"))
    assert sum(not f.is_rx for f in frames) == seen["tx"] == results["frames"]["tx"]
    assert sum(f.is_rx for f in frames) == seen["rx"] == results["frames"]["rx"]
    syncs = sum(f.arbitration_id == 0x080 for f in frames)
    assert syncs == results["cycle_stats"]["count"]


def assert_aborted(code: int, stderr: str, results: dict, *needles: str) -> None:
    assert code == 3 and results["outcome"] == "ABORTED"
    assert stderr.count("\n") == 1 and stderr.startswith("bench: aborted: ")
    for needle in needles:
        assert needle in stderr and needle in results["reason"]


def test_missing_node_aborts(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code, stderr, results = run(capsys, tmp_path, "--set", "nodes.motor1.node_id=5",
                                "--set", "nodes.motor1.boot_timeout_s=0.2",
                                "--set", "nodes.motor1.sdo_timeout_s=0.1")
    assert_aborted(code, stderr, results, "node 5 missing")
    assert results["measurements"] == {}


def test_sdo_abort_is_named_with_its_code(capsys: pytest.CaptureFixture[str],
                                          tmp_path: Path) -> None:
    # The master's EDS allows more than the device does: the device aborts the write.
    eds = EPOS4_EDS_PATH.read_text()
    at = eds.index("HighLimit=50000", eds.index("[607F]"))
    lax = tmp_path / "lax.eds"
    lax.write_text(eds[:at] + "HighLimit=90000" + eds[at + len("HighLimit=50000"):])
    code, stderr, results = run(capsys, tmp_path / "runs", "--set",
                                f"nodes.motor1.od_file='{lax}'", "--set",
                                "nodes.motor1.max_velocity_rad_s=6000")
    assert_aborted(code, stderr, results, "node 1: SDO abort 0x06090031", "at 0x607F:00")


def test_heartbeat_loss_aborts_and_keeps_the_data(capsys: pytest.CaptureFixture[str],
                                                  tmp_path: Path) -> None:
    code, stderr, results = run(
        capsys, tmp_path, "--set", "nodes.motor1.heartbeat_timeout_s=0.15",
        "--set", "sim.faults=[{ kind = 'heartbeat_stop', node_id = 1, at_s = 0.05 }]")
    assert_aborted(code, stderr, results, "node 1: heartbeat lost")
    folder = folder_of(results, tmp_path)
    cycles = results["cycle_stats"]["count"]
    assert 150 < cycles < 300
    rows = pq.read_table(folder / "signals.parquet").num_rows
    before_teardown, ramp, _ = teardown_of(folder, 1)
    assert rows == before_teardown - 1  # the failing cycle and teardown's are not recorded
    assert cycles == before_teardown + ramp
    assert sum(1 for _ in can.LogReader(folder / "trace.asc")) == sum(results["frames"].values())


def test_interrupt_runs_teardown_and_aborts(capsys: pytest.CaptureFixture[str], tmp_path: Path,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    def interrupted(*_args: object) -> None:
        raise KeyboardInterrupt
    monkeypatch.setattr(DriveCheck, "_cst", interrupted)
    code, stderr, results = run(capsys, tmp_path)
    assert_aborted(code, stderr, results, "interrupted (Ctrl-C)")
    controlwords = [bytes(f.data[4:6]) for f in can.LogReader(
        folder_of(results, tmp_path) / "trace.asc")
        if f.arbitration_id == 0x601 and bytes(f.data[:4]) == b"\x2b\x40\x60\x00"]
    assert controlwords[-2:] == [b"\x02\x00", b"\x00\x00"]  # teardown: quick stop, disable
    assert results["measurements"]["max_following_error_rad"]["passed"]


def test_bus_load_is_checked_before_the_first_sync(capsys: pytest.CaptureFixture[str],
                                                   tmp_path: Path) -> None:
    code, stderr, results = run(capsys, tmp_path, "--set", "bench.bitrate=500000")
    assert code == 0 and stderr.startswith("bench: warning: bus load 76% per cycle")
    assert results["bus_load"]["warning"] is True
    code, stderr, results = run(capsys, tmp_path, "--set", "bench.bitrate=125000")
    assert_aborted(code, stderr, results, "bus load 304.0%")
    assert results["cycle_stats"] is None  # refused before a clock existed


def commands_before_teardown(folder: Path, node_id: int, sync: int) -> int:
    """RPDOs (set-points) the master sent to `node_id` after its `sync`-th SYNC and before
    its first controlword write by SDO or NMT command (the teardown's quick stop, disable or
    NMT stop)."""
    syncs, commands = 0, 0
    for frame in can.LogReader(folder / "trace.asc"):
        if frame.arbitration_id == 0x080:
            syncs += 1
        elif syncs >= sync and frame.arbitration_id in (0x200 + node_id, 0x300 + node_id,
                                                         0x400 + node_id):
            commands += 1
        elif syncs >= sync and (frame.arbitration_id == 0x000 or (
                0x601 <= frame.arbitration_id <= 0x67F
                and bytes(frame.data[:4]) == b"\x2b\x40\x60\x00")):
            return commands
    raise AssertionError("the master neither wrote a controlword nor sent NMT after the fault")


def test_a_drive_fault_without_emcy_aborts_within_one_cycle(capsys: pytest.CaptureFixture[str],
                                                            tmp_path: Path) -> None:
    code, stderr, results = run(
        capsys, tmp_path,
        "--set", "sim.faults=[{ kind = 'drive_fault', node_id = 1, at_s = 0.1, emcy_code = 0 }]")
    assert_aborted(code, stderr, results, "node 1: device fault")
    assert commands_before_teardown(folder_of(results, tmp_path), 1, round(0.1 / 1e-3)) <= 1


def test_a_sensor_emcy_aborts_the_run(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code, stderr, results = run(
        capsys, tmp_path, "--set", "nodes.shaft={kind='encoder', node_id=5, counts_per_rev=4096}",
        "--set", "sim.faults=[{ kind = 'drive_fault', node_id = 5, at_s = 0.1, "
                 "emcy_code = 0x7320 }]")
    assert_aborted(code, stderr, results, "node 5: device fault 0x7320")
    assert commands_before_teardown(folder_of(results, tmp_path), 1, round(0.1 / 1e-3)) <= 1


TPDO_GARBAGE = (r"node 1: TPDO[12] frame 0x[12]81 \[[0-9a-f ]*\] (is \d bytes, its mapping \d"
                r"|is the second in SYNC cycle \d+)")


@pytest.mark.parametrize(("fault", "reason"), [
    ("{ kind = 'garbage', node_id = 1, at_s = 0.1, count = 3, seed = 3 }", TPDO_GARBAGE),
    ("{ kind = 'garbage', node_id = 1, at_s = 0.1, cob_id = 0x281, seed = 8 }", TPDO_GARBAGE),
    ("{ kind = 'corrupt_frames', node_id = 1, at_s = 0.1 }",
     r"node 1: (TPDO1|heartbeat) frame 0x(181|701) \[[0-9a-f ]*\] is "),
], ids=["random-on-tpdo1", "random-on-tpdo2", "one-byte-short"])
def test_garbage_on_the_masters_cob_ids_aborts_naming_node_and_frame(
        capsys: pytest.CaptureFixture[str], tmp_path: Path, fault: str, reason: str) -> None:
    code, stderr, results = run(capsys, tmp_path, "--set", f"sim.faults=[{fault}]")
    assert_aborted(code, stderr, results, "node 1: ")
    assert re.search(reason, results["reason"]), results["reason"]
    assert commands_before_teardown(folder_of(results, tmp_path), 1, round(0.1 / 1e-3)) <= 1


MOTOR2 = ("nodes.motor2={kind='epos4', node_id=2, increments_per_rev=4096, "
          "rated_torque_nm=0.5, max_velocity_rad_s=500.0, max_torque_nm=0.5}")


def teardown_of(folder: Path, node_id: int) -> tuple[int, int, int]:
    """(SYNCs before the quick stop of `node_id`, SYNCs from it to its disable, its TPDO2
    velocity in rpm at the disable) from the trace."""
    syncs, quick_stop, velocity_rpm = 0, None, 0
    for frame in can.LogReader(folder / "trace.asc"):
        data = bytes(frame.data)
        if frame.arbitration_id == 0x080:
            syncs += 1
        elif frame.arbitration_id == 0x280 + node_id:
            velocity_rpm = int.from_bytes(data[:4], "little", signed=True)
        elif frame.arbitration_id == 0x600 + node_id and data[:6] == b"\x2b\x40\x60\x00\x02\x00":
            quick_stop = syncs
        elif (frame.arbitration_id == 0x600 + node_id and quick_stop is not None
              and data[:6] == b"\x2b\x40\x60\x00\x00\x00"):
            return quick_stop, syncs - quick_stop, velocity_rpm
    raise AssertionError(f"no quick stop and disable of node {node_id} in the trace")


def test_heartbeat_loss_on_one_drive_ramps_every_drive_down_together(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code, stderr, results = run(  # two drives with every actual value: a 2 ms cycle
        capsys, tmp_path, "--set", MOTOR2, "--set", "bench.cycle_period_s=0.002",
        "--set", "nodes.motor1.heartbeat_timeout_s=0.19",
        "--set", "sim.faults=[{ kind = 'heartbeat_stop', node_id = 1, at_s = 0.15 }]")
    assert_aborted(code, stderr, results, "node 1: heartbeat lost")
    folder = folder_of(results, tmp_path)
    stop_1, _, _ = teardown_of(folder, 1)
    stop_2, ramp_2, rpm_2 = teardown_of(folder, 2)
    assert 0.29 <= stop_1 * 0.002 <= 0.30  # lost in the CST push
    assert stop_2 == stop_1  # both quick-stopped before any teardown cycle
    assert ramp_2 >= 2 and abs(rpm_2) < 10  # on its quick-stop ramp to rest, then disabled


@pytest.mark.parametrize("signal_name", ["SIGINT", "SIGTERM"])
def test_a_second_interrupt_does_not_interrupt_the_teardown(
        capsys: pytest.CaptureFixture[str], tmp_path: Path, drive_states_on_bus,
        signal_name: str) -> None:
    """The second signal comes with the first frame the teardown sends, a few ms after the
    first (in the CST push): both drives still end disabled, the run ABORTED."""
    code, stderr, results = run(
        capsys, tmp_path, "--set", MOTOR2, "--set", "bench.cycle_period_s=0.002",
        "--set", f"sim.faults=[{{ kind = 'signal', signal = '{signal_name}', at_s = 0.28, "
                 "count = 2 }]")
    assert_aborted(code, stderr, results, "interrupted (")
    folder = folder_of(results, tmp_path)
    assert set(drive_states_on_bus(folder).values()) == {State.SWITCH_ON_DISABLED}
    for node_id in (1, 2):
        _, ramp, rpm = teardown_of(folder, node_id)
        assert ramp >= 2 and abs(rpm) < 10


def test_the_master_produces_its_heartbeat_on_bench_time_and_every_drive_consumes_it(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code, _, results = run(capsys, tmp_path)
    assert code == 0
    syncs, beats, consumer = 0, [], None
    for frame in can.LogReader(folder_of(results, tmp_path) / "trace.asc"):
        data = bytes(frame.data)
        if frame.arbitration_id == 0x080:
            syncs += 1
        elif frame.arbitration_id == 0x77F and not frame.is_rx:
            assert data == b"\x05"  # OPERATIONAL
            beats.append(syncs)
        elif frame.arbitration_id == 0x601 and data[:4] == b"\x23\x16\x10\x01":
            consumer = int.from_bytes(data[4:], "little")
    assert consumer == 127 << 16 | 150  # the master, 150 ms
    assert beats[0] == 0 and {b - a for a, b in itertools.pairwise(beats)} == {50}  # 50 ms
    assert syncs - beats[-1] < 50
