"""Signals land in Parquet row groups and a rerun recording; the trace reads back via LogReader."""

import math
import subprocess
import sys
from pathlib import Path

import can
import pyarrow.parquet as pq
import pytest

from bench.signal_recorder import SignalRecorder
from bench.trace import TraceWriter


def test_signals_flush_in_row_groups(tmp_path: Path) -> None:
    recorder = SignalRecorder(tmp_path / "s.parquet", tmp_path / "s.rrd", "run-1", flush_rows=4)
    for cycle in range(1, 11):
        values = {"a_rad": cycle * 0.1, "b_nm": -cycle}
        if cycle == 5:
            del values["b_nm"]
        recorder.record(cycle, cycle * 1e-3, values)
    with pytest.raises(ValueError, match="c_m"):
        recorder.record(11, 0.011, {"c_m": 1.0})
    with pytest.raises(ValueError, match="'time_s'"):  # a column of its own, not a signal
        recorder.record(11, 0.011, {"a_rad": 1.0, "time_s": 0.5})
    recorder.close()
    parquet = pq.ParquetFile(tmp_path / "s.parquet")
    assert parquet.metadata.num_row_groups == 3
    table = parquet.read().to_pydict()
    assert table["cycle"] == list(range(1, 11))
    assert table["time_s"][-1] == pytest.approx(0.010)
    assert math.isnan(table["b_nm"][4]) and table["b_nm"][5] == -6
    assert (tmp_path / "s.rrd").stat().st_size > 0


def test_recording_opens_in_rerun(tmp_path: Path) -> None:
    recorder = SignalRecorder(tmp_path / "s.parquet", tmp_path / "s.rrd", "run-2")
    for cycle in range(1, 101):
        recorder.record(cycle, cycle * 1e-3, {"x_rad": math.sin(cycle)})
    recorder.close()
    verified = subprocess.run(
        [sys.executable, "-m", "rerun", "rrd", "verify", str(tmp_path / "s.rrd")],
        capture_output=True, text=True, timeout=60, check=False)
    assert verified.returncode == 0, verified.stderr


def test_empty_run_still_leaves_a_table(tmp_path: Path) -> None:
    SignalRecorder(tmp_path / "s.parquet", tmp_path / "s.rrd", "run-3").close()
    assert pq.read_table(tmp_path / "s.parquet").num_rows == 0


def test_trace_keeps_every_frame_and_its_direction(tmp_path: Path) -> None:
    trace = TraceWriter(tmp_path / "t.asc")
    for i in range(20):
        trace.on_frame(can.Message(timestamp=100.0 + i * 1e-3, arbitration_id=0x181 + i % 2,
                                   data=bytes([i] * (i % 9)), is_extended_id=False), i % 3 == 0)
    trace.flush()
    assert len(list(can.LogReader(tmp_path / "t.asc"))) == 20  # complete before close, too
    trace.close()
    frames = list(can.LogReader(tmp_path / "t.asc"))
    assert trace.frames == {"tx": 7, "rx": 13}
    assert [f.is_rx for f in frames] == [i % 3 != 0 for i in range(20)]
    assert [bytes(f.data) for f in frames] == [bytes([i] * (i % 9)) for i in range(20)]


def test_signals_are_grouped_by_device_and_unit_for_the_viewer(tmp_path: Path) -> None:
    from bench.live_view import signal_groups

    recorder = SignalRecorder(tmp_path / "s.parquet", tmp_path / "s.rrd", "run-4",
                              devices=("motor1", "motor2"))
    for cycle in range(1, 4):
        recorder.record(cycle, cycle * 1e-3, {
            "motor1_position_rad": 0.1, "motor1_torque_nm": 0.2, "motor1_target_position_rad":
            0.1, "motor2_position_rad": 0.3, "link_rad": 0.0, "phase": "sweep",
            "tracker_valid": True})
    recorder.close()
    table = pq.read_table(tmp_path / "s.parquet")
    assert signal_groups(table.schema) == {
        "motor1": {"rad": ["signals/motor1/motor1_position_rad",
                           "signals/motor1/motor1_target_position_rad"],
                   "N m": ["signals/motor1/motor1_torque_nm"]},
        "motor2": {"rad": ["signals/motor2/motor2_position_rad"]},
        "bench": {"rad": ["signals/bench/link_rad"], "state": ["signals/bench/phase"],
                  "1": ["signals/bench/tracker_valid"]}}
    assert table.column("phase").to_pylist() == ["sweep"] * 3
    assert table.column("tracker_valid").to_pylist() == [True] * 3


def test_a_viewer_that_does_not_answer_costs_only_a_warning(
        tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    import socket

    with socket.socket() as probe:  # a port nobody listens on once the probe is closed
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    recorder = SignalRecorder(tmp_path / "s.parquet", tmp_path / "s.rrd", "run-5",
                              view=str(port))
    recorder.record(1, 1e-3, {"x_rad": 1.0})
    recorder.close()
    assert "no rerun viewer answers at rerun+http://127.0.0.1:" in caplog.text
    assert pq.read_table(tmp_path / "s.parquet").num_rows == 1


def test_trace_lines_are_the_lines_python_cans_writer_writes(tmp_path: Path) -> None:
    frames = [can.Message(timestamp=50.0 + i * 1.5e-4,
                          arbitration_id=(0x080, 0x181, 0x7FF)[i % 3],
                          data=bytes((i * 37 + k) % 256 for k in range(i % 9)),
                          is_extended_id=False, is_rx=i % 4 != 0) for i in range(40)]
    trace = TraceWriter(tmp_path / "ours.asc")
    theirs = can.ASCWriter(tmp_path / "theirs.asc")
    for frame in frames:
        trace.on_frame(frame, not frame.is_rx)
        theirs.on_message_received(frame)
    trace.close()
    theirs.stop()

    def body(path: Path) -> list[str]:
        """The data frame lines: time, channel, COB-ID, direction, "d", DLC, data."""
        return [line for line in path.read_text().splitlines() if line.split()[4:5] == ["d"]]
    assert len(body(tmp_path / "ours.asc")) == 40
    assert body(tmp_path / "ours.asc") == body(tmp_path / "theirs.asc")
