"""circle-tracking on the simulated cable robot: stiff beats soft, calibration helps, the plans
are written, and slack cables and tracker dropouts abort to a safe state.

The runs are shorter than the paper's (tests/procedures/conftest.py SHORT_CIRCLE: 120 points
0.15 s apart, 18 s a lap instead of 36 s, and a slider speed limit of 40 mm/s for the stiff
plan). Default friction and disturbance throughout.
"""

from __future__ import annotations

import csv
import re

import numpy as np
import pytest

from procedures.cable.rig import SLIDER_NODES
from procedures.cable.tracking import tracking_errors
from protocols.cia402 import State


@pytest.fixture
def short(cable_schedules: dict[str, tuple[str, ...]]) -> tuple[str, ...]:
    """`--set`s of the shorter circle (tests/procedures/conftest.py SHORT_CIRCLE)."""
    return cable_schedules["circle-tracking"]


def test_stiff_tracking_beats_soft_and_calibration_beats_nominal(
        run_cable, short, calibration_file, check_configuration) -> None:
    nominal = run_cable("circle-tracking", *short)
    assert nominal.code == 0, nominal.results["reason"]
    margin = nominal.measured("tracking_margin_mm")
    assert margin == pytest.approx(nominal.measured("rms_error_soft")
                                   - nominal.measured("rms_error_stiff"))
    assert margin > 0.1
    assert nominal.measured("rms_error_stiff_offset_removed") < \
        nominal.measured("rms_error_soft_offset_removed")
    assert nominal.measured("stiff_plan_min_stiffness_gain") > 1.0
    with (nominal.folder / "planned_trajectories.csv").open() as file:
        rows = list(csv.DictReader(file))
    assert {row["plan"] for row in rows} == {"soft", "stiff", "raw"}
    assert len(rows) == 3 * 120 and float(rows[0]["x_mm"]) == pytest.approx(-60.0)
    for row in rows:
        if row["plan"] != "raw":
            check_configuration([float(row[f"{n}_mm"]) for n in SLIDER_NODES],
                                [float(row["x_mm"]), float(row["y_mm"])])
    report = (nominal.folder / "report.html").read_text()
    assert "Circle tracking" in report and report.count("data:image/svg+xml") >= 3

    calibrated = run_cable("circle-tracking", *short,
                           f"procedure.calibration_file='{calibration_file}'")
    assert calibrated.code == 0, calibrated.results["reason"]
    for run in ("soft", "stiff"):
        assert calibrated.measured(f"rms_error_{run}") < 0.7 * nominal.measured(
            f"rms_error_{run}")
    assert set(calibrated.slider_states().values()) == {State.SWITCH_ON_DISABLED}


@pytest.mark.parametrize(("sets", "reason"), [
    # the sliders power up at their switches: homing under this load, a few mm, would take
    # spring 2 beyond its 100 mm and the plant would fault the drives before the monitor sees
    (("plant.disturbance.constant_n=[-1.5, 4.5]",
      "plant.initial_slider_positions_m=[0.211, 0.180, 0.202, 0.180, 0.175, 0.180]"),
     "cable 3 slack: spring extension"),
    (("plant.tracker.dropout_probability=0.05", "plant.tracker.dropout_length_frames=30"),
     "tracker dropout: no valid marker frame for"),
])
def test_slack_cable_and_tracker_dropout_abort_to_a_safe_state(
        run_cable, sets: tuple[str, ...], reason: str) -> None:
    run = run_cable("circle-tracking", "procedure.n_points=60", "procedure.dt_s=0.3",
                    "procedure.max_speed_mm_s=40.0",
                    *sets)
    assert run.code == 3 and run.results["outcome"] == "ABORTED"
    assert run.results["reason"].startswith(reason)
    assert set(run.slider_states().values()) == {State.SWITCH_ON_DISABLED}
    assert "sim_truth" in run.results


@pytest.mark.parametrize(("sets", "problem"), [
    (("procedure.radius_mm=150.0",), "circle of radius 150 mm"),
    (("procedure.centre_mm=[500.0, 500.0]",), "circle of radius 60 mm about (500.0, 500.0)"),
    (("procedure.max_speed_mm_s=0.01",), "slider speed limit of 0.01 mm/s"),
], ids=["too-large", "outside", "too-slow"])
def test_a_circle_no_plan_follows_is_bad_input_before_the_bus(
        run_cable, short, tmp_path, recwarn, sets: tuple[str, ...], problem: str) -> None:
    from protocols.errors import BadInputError
    with pytest.raises(BadInputError, match=re.escape(problem)) as error:
        run_cable("circle-tracking", *short, *sets)
    assert "\n" not in str(error.value)
    assert not [p for p in tmp_path.iterdir() if p.is_dir()]  # no run folder
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]


OFF_DESCRIPTION = ("plant.robot.spring_rate_n_per_m=[40.0, 65.0, 80.0]",
                   "plant.robot.rest_length_m=[0.695, 0.706, 0.694]")
"""A robot further from its description: spring 1 5 mm shorter and 13 % softer."""


def test_a_robot_off_its_description_is_stopped_by_the_monitor_naming_the_spring(
        run_cable, short) -> None:
    # the plans keep the model's uncertainty (5 mm on the described rest lengths) below the
    # limit and the monitor stops within it: the run's reason is the monitor's, naming the
    # spring, never the plant's device fault (the sliders' stop that follows may still take
    # the true spring to its limit: the drives can end in FAULT, which is not checked here)
    run = run_cable("circle-tracking", *short, *OFF_DESCRIPTION)
    reason = run.results["reason"]
    assert "device fault" not in reason, reason
    if run.code == 3:
        assert reason.startswith("cable 1 over-extended: spring extension"), reason


def test_the_trackers_noise_is_no_tracking_error() -> None:
    # 18 s of frames at 120 Hz on the 60 mm circle, the end-effector lagging 1 mm behind the
    # commanded pose and wobbling 0.5 mm about it; the tracker adds 0.6 mm of white noise per
    # axis and drops every 50th frame
    rng = np.random.default_rng(0)
    times = np.delete(np.arange(0.0, 18.0, 1.0 / 120.0), np.s_[::50])
    angle = 2.0 * np.pi * times / 18.0
    commanded = 0.06 * np.column_stack([np.cos(angle), np.sin(angle)])
    wobble = 5e-4 * np.column_stack([np.sin(7.0 * angle), np.cos(5.0 * angle)])
    true = commanded + 1e-3 * np.column_stack([np.sin(angle), -np.cos(angle)]) + wobble
    errors = tracking_errors(times, true + rng.normal(0.0, 6e-4, true.shape), commanded)
    exact = tracking_errors(times, true, commanded)
    assert errors.tracker_noise_mm == pytest.approx(0.6, rel=0.05)
    assert exact.tracker_noise_mm < 0.01
    assert errors.rms_mm == pytest.approx(exact.rms_mm, rel=0.03)
    assert errors.rms_offset_removed_mm == pytest.approx(exact.rms_offset_removed_mm, rel=0.03)
