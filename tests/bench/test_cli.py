"""`bench` command line: help, version, list, runs, and bad input -> exit 2 with one line."""

from pathlib import Path

import pytest

from bench.cli import main


def run_cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    try:
        code = main(list(argv))
    except SystemExit as exit_:
        code = int(exit_.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def test_help_and_version(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run_cli(capsys, "--help")
    assert code == 0 and "run" in out and "sim" in out
    code, out, _ = run_cli(capsys, "--version")
    assert code == 0 and out.startswith("bench (stiffbench) ")


def test_list_shows_procedures_with_bench(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run_cli(capsys, "list")
    assert code == 0
    assert any(line.startswith("drive-check") and "[single-drive]" in line
               for line in out.splitlines())


@pytest.mark.parametrize(("argv", "message"), [
    (["run", "no-such-procedure"], "unknown procedure 'no-such-procedure'"),
    (["run", "drive-check", "--set", "plant.fooo=1"], "unknown key 'plant.fooo'"),
    (["run", "drive-check", "--set", "procedure.csp_move_s=-3"],
     "'procedure.csp_move_s' = -3: must be > 0"),
    (["run", "drive-check", "--set", "nodes.motor1.node_id=300"],
     "'nodes.motor1.node_id' = 300: must be <= 127"),
    (["run", "drive-check", "--set", "bench.name=warp"], "'bench.name' = 'warp': unknown bench"),
    (["run", "drive-check", "--set", "nope"], "--set 'nope': expected dotted.key=value"),
    (["run", "drive-check", "--bus", "warpdrive:0"], "unknown python-can interface 'warpdrive'"),
    (["run", "drive-check", "--config", "/nonexistent/x.toml"], "not found"),
    (["run"], "the following arguments are required: procedure"),
    (["sim", "single-drive", "--bus", "virtual:x", "--set", "plant.fooo=1"],
     "unknown key 'plant.fooo'"),
])
def test_bad_input_exits_2_with_one_line(capsys: pytest.CaptureFixture[str], tmp_path: Path,
                                         argv: list[str], message: str) -> None:
    out_args = ["--out", str(tmp_path)] if argv[0] == "run" and len(argv) > 1 else []
    code, _, err = run_cli(capsys, *argv, *out_args)
    assert code == 2
    assert err.count("\n") == 1 and message in err, err
    assert not any(tmp_path.iterdir())  # bad input leaves no run folder


def test_bad_config_file_value(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    config = tmp_path / "my.toml"
    config.write_text("[procedure]\ncst_torque_nm = 50.0\n")
    code, _, err = run_cli(capsys, "run", "drive-check", "--config", str(config),
                           "--out", str(tmp_path / "runs"))
    assert code == 2 and err == "bench: error: 'procedure.cst_torque_nm' = 50.0: must be <= 10.0\n"


def test_show_lists_parameters_with_bounds_and_measurements_with_units(
        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["show", "drive-check"]) == 0
    out = capsys.readouterr().out
    assert "default bench: single-drive" in out
    assert "  csp_move_rad = 1.0  (> 0, <= 100)" in out
    assert "  max_following_error_rad (rad) [, 0.05]" in out


def test_show_names_an_unknown_procedure(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["show", "nope"]) == 2
    assert capsys.readouterr().err.startswith("bench: error: unknown procedure 'nope'")
