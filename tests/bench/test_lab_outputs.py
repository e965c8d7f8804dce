"""What a lab does with runs: metadata, limits per DUT, self-describing signals, a DBC that
decodes the trace, the live view, progress and summary, reports (HTML and PDF), comparison,
history. Runs are short: drive-check, and the quick spring calibration of the procedure tests.
"""

from __future__ import annotations

import io
import json
import math
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import can
import cantools
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from bench import index
from bench.cli import main
from bench.report import load_sections
from bench.session import RunRequest, run_procedure

QUICK_CALIBRATION = ("procedure.steps=5", "procedure.move_speed_mm_s=40.0",
                     "procedure.settle_s=0.3", "procedure.average_s=0.3",
                     "procedure.tare_s=0.2", "procedure.pose_average_s=0.3")
"""The short spring calibration of tests/procedures/conftest.py."""
STIFFER_SPRING_1 = "plant.robot.spring_rate_n_per_m=[49.5, 53.90, 91.52]"
"""The true spring of cable 1 4.5 % stiffer than the default plant's (47.38 N/m)."""
LIMITS = """
[run]
station = "bench A"

[limits]
max_following_error_rad = { high = 0.04 }

[limits.dut.SN-1]
csp_position_error_rad = {}
"""


@dataclass(frozen=True)
class Runs:
    """The runs these tests look at, in one folder of run folders."""

    out: Path
    drive_a: Path
    drive_b: Path
    spring_a: Path
    spring_b: Path


def _run(out: Path, procedure: str, *sets: str, **options: object) -> Path:
    _, folder = run_procedure(RunRequest(procedure=procedure, sets=sets, out_dir=out,
                                         **options),  # type: ignore[arg-type]
                              stdin=io.StringIO(), stderr=io.StringIO())
    return folder.path


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> Runs:
    out = tmp_path_factory.mktemp("lab")
    config = out.parent / "limits.toml"
    config.write_text(LIMITS)
    return Runs(out, _run(out, "drive-check", config_file=config, dut="SN-1", operator="ada"),
                _run(out, "drive-check", config_file=config, dut="SN-2"),
                _run(out, "spring-calibration", *QUICK_CALIBRATION),
                _run(out, "spring-calibration", *QUICK_CALIBRATION, STIFFER_SPRING_1))


def results(folder: Path) -> dict:
    return json.loads((folder / "results.json").read_text())


def test_run_metadata_in_results_index_and_report(runs: Runs) -> None:
    meta = results(runs.drive_a)["metadata"]
    assert (meta["dut"], meta["operator"], meta["station"]) == ("SN-1", "ada", "bench A")
    assert meta["host"] == socket.gethostname()
    assert results(runs.drive_a)["software_version"]
    if (Path(__file__).resolve().parents[2] / ".git").exists():
        assert re.fullmatch(r"[0-9a-f]{40}", meta["git_commit"])
    row = next(r for r in index.list_runs(runs.out) if r.run_id == runs.drive_a.name)
    assert (row.dut, row.operator, row.folder) == ("SN-1", "ada", str(runs.drive_a))
    page = (runs.drive_a / "report.html").read_text()
    header = page[:page.index("<nav>")]
    assert all(text in header for text in ("SN-1", "ada", "bench A", meta["host"]))


def test_limits_apply_per_dut_and_the_report_says_which(runs: Runs) -> None:
    a, b = results(runs.drive_a)["measurements"], results(runs.drive_b)["measurements"]
    assert a["max_following_error_rad"]["high"] == 0.04 == b["max_following_error_rad"]["high"]
    assert a["max_following_error_rad"]["limits_source"] == "config [limits]"
    unlimited = a["csp_position_error_rad"]
    assert (unlimited["low"], unlimited["high"], unlimited["passed"]) == (None, None, None)
    assert unlimited["limits_source"] == "config [limits.dut.SN-1]"
    assert b["csp_position_error_rad"]["high"] == 0.005  # SN-2: the procedure's limit
    assert b["csp_position_error_rad"]["limits_source"] == "procedure"
    page = (runs.drive_a / "report.html").read_text()
    row = page[page.index(">csp_position_error_rad<"):].split("</tr>")[0]
    assert "config [limits.dut.SN-1]" in row and ">—<" in row and "PASS" not in row


@pytest.mark.parametrize(("limits", "message"), [
    ("[limits]\nno_such = { high = 1.0 }\n", "unknown key 'limits.no_such': no measurement "
                                             "of drive-check"),
    ("[limits]\nmax_following_error_rad = { low = 2.0, high = 1.0 }\n", "low 2 is above high 1"),
    ("[limits]\nmax_following_error_rad = { high = 'x' }\n",
     "'limits.max_following_error_rad.high' = 'x': must be a finite number"),
    ("[limits.circle-tracking]\nnope = { high = 1.0 }\n",
     "unknown key 'limits.circle-tracking.nope'"),
])
def test_bad_limits_are_one_line_errors(capsys: pytest.CaptureFixture[str], tmp_path: Path,
                                        limits: str, message: str) -> None:
    config = tmp_path / "bad.toml"
    config.write_text(limits)
    assert main(["run", "drive-check", "--config", str(config), "--out",
                 str(tmp_path / "runs")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err


def test_signals_describe_themselves(runs: Runs) -> None:
    table = pq.read_table(runs.drive_a / "signals.parquet")
    schema = table.schema
    assert schema.metadata[b"stiffbench.run_id"] == runs.drive_a.name.encode()
    position = schema.field("motor1_position_rad").metadata
    assert position[b"unit"] == b"rad" and position[b"device"] == b"motor1"
    assert position[b"description"] == b"motor1 position (rad)"
    assert schema.field("motor1_torque_nm").metadata[b"unit"] == b"N m"
    spring = pq.read_table(runs.spring_a / "signals.parquet")
    assert pa.types.is_dictionary(spring.schema.field("cable").type)
    assert set(spring.column("cable").to_pylist()) == {"none", "cable 1", "cable 2", "cable 3"}
    assert spring.schema.field("tracker_valid").type == pa.bool_()
    assert spring.schema.field("tracker_x_m").metadata[b"unit"] == b"m"


def test_the_dbc_decodes_the_trace_into_the_recorded_signals(runs: Runs) -> None:
    database = cantools.database.load_file(str(runs.drive_a / "pdo_mapping.dbc"))
    tpdo1 = database.get_message_by_name("motor1_TPDO1")  # statusword, position actual
    tpdo2 = database.get_message_by_name("motor1_TPDO2")  # velocity, torque actual
    assert (tpdo1.frame_id, tpdo2.frame_id) == (0x181, 0x281)
    decoded: dict[int, dict[str, float]] = {}
    cycle = 0
    for frame in can.LogReader(str(runs.drive_a / "trace.asc")):
        if frame.arbitration_id == 0x080:
            cycle += 1
        elif frame.arbitration_id in (tpdo1.frame_id, tpdo2.frame_id) and cycle:
            decoded.setdefault(cycle, {}).update(
                database.decode_message(frame.arbitration_id, bytes(frame.data)))
    table = pq.read_table(runs.drive_a / "signals.parquet").to_pydict()
    compared = 0
    for n, position, torque in zip(table["cycle"], table["motor1_position_rad"],
                                   table["motor1_torque_nm"], strict=True):
        values = decoded[n]
        assert values["motor1_Position_actual_value"] == pytest.approx(position, abs=1e-12)
        assert values["motor1_Torque_actual_value"] == pytest.approx(torque, abs=1e-12)
        compared += 1
    assert compared == len(table["cycle"]) > 300
    assert tpdo1.get_signal_by_name("motor1_Position_actual_value").unit == "rad"
    alignment = results(runs.drive_a)["trace_alignment"]
    assert alignment["sync_cob_id"] == 0x080 and alignment["cycle_period_s"] == 0.001
    dictionaries = list((runs.drive_a / "dictionaries").iterdir())
    assert [p.name for p in dictionaries] == ["motor1-1.eds"]
    import canopen

    od = canopen.import_od(str(dictionaries[0]), 1)
    assert od[0x6064].name == "Position actual value"


def test_progress_lines_and_the_summary_table(capsys: pytest.CaptureFixture[str],
                                              tmp_path: Path) -> None:
    assert main(["run", "drive-check", "--out", str(tmp_path)]) == 0
    out, err = capsys.readouterr()
    lines = out.splitlines()
    assert err == ""
    assert any(line.startswith("drive-check: ") and "elapsed, eta" in line and "CSP move" in line
               for line in lines)
    header = next(k for k, line in enumerate(lines) if line.startswith("measurement "))
    rows = lines[header + 2:-1]
    assert lines[-1].startswith("PASS drive-check ")
    assert [r.split()[0] for r in rows] == ["drives_enabled", "max_following_error_rad",
                                             "csp_position_error_rad",
                                             "cst_acceleration_rad_s2",
                                             "cst_acceleration_rel_ci95"]
    acceleration = next(r for r in rows if r.startswith("cst_acceleration_rad_s2"))
    assert "rad/s^2" in acceleration and "± " in acceleration and "PASS" in acceleration
    assert rows[0].split()[1] == "1"  # a count as an integer
    unit_column = lines[header].index("unit")
    assert all(row[unit_column - 2:unit_column] == "  " for row in rows)  # aligned columns


def test_a_terminal_gets_a_bar_not_lines(tmp_path: Path) -> None:
    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    stderr, stdout = Terminal(), io.StringIO()
    record, _ = run_procedure(RunRequest(procedure="drive-check", out_dir=tmp_path),
                              stdin=io.StringIO(), stderr=stderr, stdout=stdout)
    assert record.outcome.value == "PASS"
    assert stdout.getvalue() == "" and "drive-check" in stderr.getvalue()


def test_view_streams_entities_and_events_to_a_viewer(tmp_path: Path) -> None:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    received = tmp_path / "received.rrd"
    rerun = (sys.executable, "-m", "rerun")  # rerun-sdk's command line, whatever PATH says
    viewer = subprocess.Popen([*rerun, "--bind", "127.0.0.1", "--port", str(port), "--save",
                               str(received)], stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True,
                              start_new_session=True)  # `-m rerun` starts the viewer binary
    try:
        assert viewer.stdout is not None
        for line in viewer.stdout:  # wait until it listens
            if "Listening for gRPC" in line:
                break
        _, folder = run_procedure(
            RunRequest(procedure="drive-check", out_dir=tmp_path / "runs",
                       view=f"127.0.0.1:{port}"), stdin=io.StringIO(), stderr=io.StringIO())
    finally:  # the whole group: terminating the python wrapper alone left the binary running
        os.killpg(viewer.pid, signal.SIGTERM)
        viewer.wait(timeout=30)
    printed = subprocess.run([*rerun, "rrd", "print", "-vvv", str(received)],
                             capture_output=True, text=True, timeout=120, check=False).stdout
    assert "/signals/motor1/motor1_position_rad" in printed and "/events" in printed
    for event in ("step: CSP move", "measurement max_following_error_rad", "outcome PASS"):
        assert event in printed, event
    assert (folder.path / "signals.rrd").stat().st_size > 0  # the file is written as well


def test_compare_flags_the_changed_spring_and_not_the_others(
        capsys: pytest.CaptureFixture[str], runs: Runs) -> None:
    assert main(["compare", str(runs.spring_a), runs.spring_b.name, "--out",
                 str(runs.out)]) == 0
    out = capsys.readouterr().out
    verdicts = {line.split()[0]: line.split()[-1] for line in out.splitlines()
                if line.startswith(("spring_rate_", "rest_length_"))}
    assert verdicts["spring_rate_1"] == "yes"
    assert [verdicts[n] for n in ("spring_rate_2", "spring_rate_3", "rest_length_2",
                                  "rest_length_3")] == ["no"] * 4
    assert verdicts.get("r_squared_min") is None  # no interval, not judged
    report = runs.out / "comparisons" / f"{runs.spring_a.name}--{runs.spring_b.name}.html"
    assert report.exists() and report.with_suffix(".pdf").exists()
    page = report.read_text()
    assert page.count("data:image/svg+xml") == 2 and "significant" in page


def test_compare_against_the_last_pass(capsys: pytest.CaptureFixture[str], runs: Runs) -> None:
    assert main(["compare", runs.spring_b.name, "--against", "last", "--out",
                 str(runs.out)]) == 0
    out = capsys.readouterr().out
    assert f"A: {runs.spring_a.name}" in out and f"B: {runs.spring_b.name}" in out
    assert main(["compare", runs.drive_a.name, "--against", "last", "--out",
                 str(runs.out)]) == 2  # no earlier PASS for SN-1
    assert "no earlier PASS of drive-check for DUT SN-1" in capsys.readouterr().err


def test_runs_filters_and_aligns(capsys: pytest.CaptureFixture[str], runs: Runs) -> None:
    assert main(["runs", "--out", str(runs.out), "--procedure", "drive-check"]) == 0
    lines = capsys.readouterr().out.splitlines()
    body = lines[2:]
    assert len(body) == 2 and all("drive-check" in line for line in body)
    starts = {line.index(str(runs.out)) for line in body}
    assert len(starts) == 1  # the folder column starts at the same place on every line
    assert main(["runs", "--out", str(runs.out), "--dut", "SN-2"]) == 0
    assert [line.split()[0] for line in capsys.readouterr().out.splitlines()[2:]] == [
        runs.drive_b.name]
    assert main(["runs", "--out", str(runs.out), "--outcome", "fail"]) == 0
    assert "no runs" in capsys.readouterr().out
    assert main(["runs", "--out", str(runs.out), "--since", "2999-01-01"]) == 0
    assert "no runs" in capsys.readouterr().out
    assert main(["runs", "--out", str(runs.out), "--procedure", "spring-calibration",
                 "--since", "2000-01-01"]) == 0
    listed = capsys.readouterr().out
    assert runs.spring_a.name in listed and "9/9 in limits" in listed


def _pdf_pages(pdf: Path) -> int:
    info = subprocess.run(["pdfinfo", str(pdf)], capture_output=True, text=True, check=True)
    return int(re.search(r"Pages:\s+(\d+)", info.stdout).group(1))  # type: ignore[union-attr]


@pytest.mark.skipif(shutil.which("pdftoppm") is None, reason="poppler-utils not installed "
                    "(.ci/run installs it)")
def test_report_pdf_pages_keep_headings_with_what_follows(runs: Runs, tmp_path: Path) -> None:
    pdf = runs.spring_b / "report.pdf"
    pages = _pdf_pages(pdf)
    subprocess.run(["pdftoppm", "-r", "40", "-png", str(pdf), str(tmp_path / "page")],
                   check=True, timeout=120)
    assert len(list(tmp_path.glob("page-*.png"))) == pages >= 2
    headings = {"Contents", "Measurements", "Run statistics: cycles", "Run statistics: bus",
                *(s.title for s in load_sections(runs.spring_b))}
    for page in range(1, pages + 1):
        text = subprocess.run(["pdftotext", "-layout", "-f", str(page), "-l", str(page),
                               str(pdf), "-"], capture_output=True, text=True,
                              check=True).stdout
        lines = [line.strip() for line in text.splitlines() if line.strip()]
        last = [line for line in lines if not line.startswith("page ")][-1]
        assert last not in headings, f"page {page} ends with the heading {last!r}"


def test_report_html_conventions(runs: Runs) -> None:
    page = (runs.spring_b / "report.html").read_text()
    assert "data:image/svg+xml;base64," in page and "data:image/png" not in page
    assert page.index("Spring calibration</h2>") < page.index("<h2>Run statistics: cycles")
    assert page.index("<nav>") < page.index('id="measurements"')
    row = page[page.index(">spring_rate_1<"):].split("</tr>")[0]
    assert re.search(r"± [0-9.e-]+ \([0-9.]+ %\)", row), row
    cycles = page[page.index("<h2>Run statistics: cycles"):]
    count = cycles[cycles.index(">count<"):].split("</tr>")[0]
    assert re.search(r">\d+<", count) and "e+" not in count
    section = page[page.index("Spring calibration</h2>"):
                   page.index("<h2>Run statistics: cycles")]
    for header in re.findall(r"<th[^>]*>([^<]*)</th>", section):
        assert header == "spring" or "(" in header, header  # a unit on every column


def test_bench_report_rebuilds_from_the_folder(capsys: pytest.CaptureFixture[str],
                                               runs: Runs) -> None:
    html = runs.spring_a / "report.html"
    before = html.read_text()
    html.unlink()
    (runs.spring_a / "report.pdf").unlink()
    assert main(["report", runs.spring_a.name, "--out", str(runs.out)]) == 0
    assert html.read_text() == before and (runs.spring_a / "report.pdf").exists()
    assert str(html) in capsys.readouterr().out


def test_fitted_figures_carry_one_interval_convention(runs: Runs) -> None:
    measured = results(runs.spring_a)["measurements"]
    fit = results(runs.spring_a)["fits"]["spring_1"]
    assert measured["spring_rate_1"]["interval95"] == pytest.approx(
        fit["spring_rate_ci95_n_per_mm"])
    low, high = results(runs.drive_a)["measurements"]["cst_acceleration_rad_s2"]["interval95"]
    value = results(runs.drive_a)["measurements"]["cst_acceleration_rad_s2"]["value"]
    assert low < value < high and math.isclose(value - low, high - value, rel_tol=1e-9)
