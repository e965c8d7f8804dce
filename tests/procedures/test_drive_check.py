"""drive-check judges its limits: a push below the friction torque fails (exit 1)."""

import json
from pathlib import Path

import pytest

from bench.cli import main


def test_push_below_friction_fails(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code = main(["run", "drive-check", "--out", str(tmp_path),
                 "--set", "procedure.cst_torque_nm=0.0005"])  # Coulomb friction is 1 mN m
    out, err = capsys.readouterr()
    results = json.loads((Path(out.split()[-1]) / "results.json").read_text())
    assert code == 1 and results["outcome"] == "FAIL"
    assert err == f"bench: fail: {results['reason']}\n"
    assert not results["measurements"]["cst_acceleration_rad_s2"]["passed"]
    assert results["measurements"]["max_following_error_rad"]["passed"]


def test_measurements_match_the_plant_truth(capsys: pytest.CaptureFixture[str],
                                            tmp_path: Path) -> None:
    code = main(["run", "drive-check", "--out", str(tmp_path),
                 "--set", "plant.inertia_kg_m2=2e-5", "--set", "plant.coulomb_nm=0"])
    results = json.loads((Path(capsys.readouterr().out.split()[-1]) / "results.json")
                         .read_text())
    assert code == 0
    truth = results["sim_truth"]["axes"]["motor1"]
    expected = 0.01 / truth["inertia_kg_m2"]
    measured = results["fits"]["motor1_cst_velocity_ramp"]
    assert measured["slope"] == pytest.approx(expected, rel=0.03)
