"""spring-calibration on the simulated cable robot: measured springs against the plant's truth.

Tolerances: rates within 1 % and rest lengths within 1 mm of the true robot (issue 4). The
rest lengths are fitted in the nominal geometry; the true frame's vertex offsets (about 1 mm)
shift them by up to about 0.97 mm on the default robot, which is most of that tolerance.
"""

from __future__ import annotations

import json

import pytest

from protocols.cia402 import State

CABLES = (1, 2, 3)
NOISY = ("plant.tracker.noise_std_m=0.001", "plant.force_sensor.noise_std_n=0.02")
"""Five times the tracker's noise and four times the force sensor's (issue 11, item 11)."""


def assert_springs_recovered(results: dict) -> None:
    """Every rate within 1 % and rest length within 1 mm of sim_truth."""
    truth = results["sim_truth"]
    for i in CABLES:
        rate = results["measurements"][f"spring_rate_{i}"]["value"]
        assert rate == pytest.approx(truth[f"spring_rate_{i}"], rel=0.01), f"cable {i}"
        rest = results["measurements"][f"rest_length_{i}"]["value"]
        assert rest == pytest.approx(truth[f"rest_length_{i}"], abs=1.0), f"cable {i}"


def test_calibration_recovers_the_default_springs(run_cable, quick_calibration) -> None:
    run = run_cable("spring-calibration", *quick_calibration)
    assert run.code == 0, run.results["reason"]
    assert_springs_recovered(run.results)
    fit = run.results["fits"]["spring_2"]
    low, high = fit["spring_rate_ci95_n_per_mm"]
    assert low < fit["spring_rate_n_per_mm"] < high and fit["r_squared"] > 0.999
    assert run.results["measurements"]["hysteresis_max_n"]["value"] < 0.05
    calibration = json.loads((run.folder / "calibration.json").read_text())
    assert calibration["spring_rate_n_per_mm"] == pytest.approx(
        [run.measured(f"spring_rate_{i}") for i in CABLES])
    assert len(calibration["rest_length_ci95_mm"]) == 3
    report = (run.folder / "report.html").read_text()
    assert "Spring calibration" in report and report.count("data:image/svg+xml") >= 1
    assert set(run.slider_states().values()) == {State.SWITCH_ON_DISABLED}


@pytest.mark.parametrize("springs", [
    ("plant.robot.spring_rate_n_per_m=[40.0, 62.0, 80.0]",
     "plant.robot.rest_length_m=[0.705, 0.696, 0.693]"),
    ("plant.robot.spring_rate_n_per_m=[55.0, 48.0, 95.0]",),
])
def test_calibration_follows_changed_true_springs(run_cable, quick_calibration,
                                                 springs: tuple[str, ...]) -> None:
    run = run_cable("spring-calibration", *quick_calibration, *springs)
    assert run.code == 0, run.results["reason"]
    assert_springs_recovered(run.results)


def test_clamp_position_parameter_runs_without_the_tracker(run_cable, quick_calibration) -> None:
    # without the random disturbance, and the sliders powered up at their home switches (so
    # homing hardly moves them), the end-effector rests at its equilibrium there, computed once
    # with models.cable_robot.forward_kinetostatics for the default true robot
    run = run_cable("spring-calibration", *quick_calibration, "plant.disturbance.random_std_n=0",
                    "plant.initial_slider_positions_m=[0.211, 0.180, 0.202, 0.180, 0.175, 0.180]",
                    "procedure.clamp_position_mm=[0.0161, 2.8737]")
    assert run.code == 0, run.results["reason"]
    assert_springs_recovered(run.results)


@pytest.mark.parametrize("quick", [True, pytest.param(False, marks=pytest.mark.slow)],
                         ids=["short-schedule", "default-schedule"])
def test_with_more_noise_every_interval_still_holds_the_truth(
        run_cable, quick_calibration, quick: bool) -> None:
    # bench run spring-calibration --seed 7 --set plant.tracker.noise_std_m=0.001 --set
    # plant.force_sensor.noise_std_n=0.02 (rest lengths once off by more than 1 mm, outside
    # their intervals): each rate and rest length within its reported 95 % interval
    run = run_cable("spring-calibration", *(quick_calibration if quick else ()), *NOISY, seed=7)
    assert run.code == 0, run.results["reason"]
    truth = run.results["sim_truth"]
    for i in CABLES:
        for name in (f"spring_rate_{i}", f"rest_length_{i}"):
            low, high = run.results["measurements"][name]["interval95"]
            assert low <= truth[name] <= high, (name, low, truth[name], high)
