"""Bad input a user can type: exit 2, one line naming the problem, and no run folder."""

from __future__ import annotations

from pathlib import Path

import pytest

from bench.cli import main


def bench(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str]:
    """Run `bench argv...`; (exit code, stderr)."""
    code = main(list(argv))
    return code, capsys.readouterr().err


@pytest.fixture
def out(tmp_path: Path) -> Path:
    """The run folder parent of the test; it must stay empty."""
    return tmp_path / "runs"


@pytest.mark.parametrize(("arguments", "message"), [
    (["--seed", "99999999999999999999999999"],
     "'sim.seed' = 99999999999999999999999999: must be <="),
    (["--set", "nodes.motor1.max_torque_nm=inf"],
     "'nodes.motor1.max_torque_nm' = inf: input should be a finite number"),
    (["--set", "procedure.csp_move_rad=nan"], "'procedure.csp_move_rad' = nan: input should be a"),
    (["--set", "sim.faults=[{kind='drive_fault', node_id=9}]"],
     "'sim.faults[0].node_id' = 9: no node of the bench has this node-ID (nodes: 1 (motor1))"),
    (["--set", "sim.faults=[{kind='drive_fault', node_id=1, at_s=inf}]"],
     "'sim.faults[0].at_s' = inf: input should be a finite number"),
    (["--set", "nodes.motor1.od_file='/nonexistent/drive.eds'"],
     "'nodes.motor1': od_file '/nonexistent/drive.eds' not found"),
    (["--bus", ""], "bad bus spec '': expected INTERFACE:CHANNEL"),
    (["--bus", "virtual:x,a=1\n2"], "option 'a': '1\\n2' spans several lines"),
    (["--bus", "remote:localhost:99999"],  # was: ABORTED run, 'connection refused'
     "bad bus spec 'remote:localhost:99999': 'localhost:99999' is no HOST:PORT with a TCP port"),
    (["--bus", "remote:ws://:54701/"], "bad bus spec 'remote:ws://:54701/': 'ws://:54701/' is no"),
    (["--set", "procedure.csp_move_rad=0.5\nprocedure.settle_s=0.1"],
     "--set procedure.csp_move_rad: '0.5\\nprocedure.settle_s=0.1' spans several lines"),
    (["--set", "nodes.motor1.heartbeat_timeout_s=0.05"],
     "'nodes.motor1': heartbeat_timeout_s 0.05 s must exceed heartbeat_period_s 0.1 s"),
    (["--set", "nodes.extra={kind='encoder', node_id=1, counts_per_rev=4096}"],
     "'nodes.extra.node_id' = 1: node 'motor1' has the same node-ID"),
    (["--set", "bench.name=nope"], "'bench.name' = 'nope': unknown bench"),
])
def test_a_bad_value_is_named_before_any_run(capsys: pytest.CaptureFixture[str], out: Path,
                                             arguments: list[str], message: str) -> None:
    code, err = bench(capsys, "run", "drive-check", "--out", str(out), *arguments)
    assert code == 2, err
    assert message in err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert not out.exists()


def test_a_config_file_that_is_no_text_or_a_folder_is_named(
        capsys: pytest.CaptureFixture[str], out: Path, tmp_path: Path) -> None:
    binary = tmp_path / "binary.toml"
    binary.write_bytes(bytes(range(256)))
    code, err = bench(capsys, "run", "drive-check", "--out", str(out), "--config", str(binary))
    assert code == 2 and f"config file '{binary}' is not UTF-8 text" in err
    code, err = bench(capsys, "run", "drive-check", "--out", str(out), "--config", str(tmp_path))
    assert code == 2 and f"config file '{tmp_path}' is a folder" in err
    assert not out.exists()


def test_an_od_file_that_is_no_dictionary_is_named(capsys: pytest.CaptureFixture[str],
                                                    out: Path, tmp_path: Path) -> None:
    garbage = tmp_path / "garbage.eds"
    garbage.write_text("garbage\n")
    code, err = bench(capsys, "run", "drive-check", "--out", str(out),
                      "--set", f"nodes.motor1.od_file='{garbage}'")
    assert code == 2
    assert f"'nodes.motor1': od_file '{garbage}' is no readable EDS/DCF" in err
    assert err.count("\n") == 1 and not out.exists()


def test_a_home_switch_outside_the_sliders_travel_is_named(capsys: pytest.CaptureFixture[str],
                                                          out: Path) -> None:
    """Was: a run whose homing drives the slider towards its hard stop."""
    code, err = bench(capsys, "run", "spring-calibration", "--out", str(out),
                      "--set", "nodes.slider11.home_switch_m=0.5")
    assert code == 2
    assert ("'nodes.slider11': home_switch_m 0.5 m lies outside travel_m (0.04, 0.32)"
            in err)
    assert err.count("\n") == 1 and not out.exists()
