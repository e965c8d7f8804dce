"""circle-tracking on the simulated cable robot: stiff beats soft, calibration helps, the plans
are written, slack cables, tracker dropouts and a robot off its description abort to a safe
state, and what no plan follows (with the described or a calibrated robot) is refused before
the bus.

The runs are shorter than the paper's (tests/procedures/conftest.py SHORT_CIRCLE: 120 points
0.15 s apart, 18 s a lap instead of 36 s, and a slider speed limit of 40 mm/s for the stiff
plan). Default friction and disturbance throughout.
"""

from __future__ import annotations

import csv
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from bench.config import apply_sets
from models.cable_robot import CableRobotParams, forward_kinetostatics, spring_extensions
from models.planning.trajectory import SliderTrajectory
from procedures.cable.calibration import CalibratedSprings
from procedures.cable.dut import CableRobotDutDescription
from procedures.cable.rig import SLIDER_NODES
from procedures.cable.tracking import tracking_errors
from procedures.circle_tracking import CircleTracking, CircleTrackingParameters
from protocols.cia402 import State
from protocols.errors import BadInputError
from sim.plants.cable.params import CablePlantParams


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


def assert_refused_before_the_bus(run_cable, tmp_path: Path, recwarn: pytest.WarningsRecorder,
                                  sets: tuple[str, ...], problem: str) -> None:
    """circle-tracking with `sets` is bad input naming `problem` in one line: no run folder,
    no numpy RuntimeWarning."""
    with pytest.raises(BadInputError, match=re.escape(problem)) as error:
        run_cable("circle-tracking", *sets)
    assert "\n" not in str(error.value)
    assert not [p for p in tmp_path.iterdir() if p.is_dir()]  # no run folder
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]


@pytest.mark.parametrize(("sets", "problem"), [
    (("procedure.radius_mm=150.0",), "circle of radius 150 mm"),
    (("procedure.centre_mm=[500.0, 500.0]",), "circle of radius 60 mm about (500.0, 500.0)"),
    (("procedure.max_speed_mm_s=0.01",), "slider speed limit of 0.01 mm/s"),
], ids=["too-large", "outside", "too-slow"])
def test_a_circle_no_plan_follows_is_bad_input_before_the_bus(
        run_cable, short, tmp_path, recwarn, sets: tuple[str, ...], problem: str) -> None:
    assert_refused_before_the_bus(run_cable, tmp_path, recwarn, (*short, *sets), problem)


OFF_DESCRIPTION = ("plant.robot.spring_rate_n_per_m=[40.0, 65.0, 80.0]",
                   "plant.robot.rest_length_m=[0.695, 0.706, 0.694]")
"""A robot further from its description: spring 1 5 mm shorter and 13 % softer."""


def test_a_robot_off_its_description_is_stopped_by_the_monitor_naming_the_spring(
        run_cable, short) -> None:
    # the plans keep the model's uncertainty (5 mm on the described rest lengths) below the
    # limit and the monitor stops within it: the run's reason is the monitor's, naming the
    # spring, while the true spring is still inside its 100 mm (issue 11, item 10): the plant
    # never faults the drives, which the teardown leaves disabled, not in FAULT
    run = run_cable("circle-tracking", *short, *OFF_DESCRIPTION)
    reason = run.results["reason"]
    assert run.code == 3, reason
    assert reason.startswith("cable 1 over-extended: spring extension"), reason
    truth = run.results["sim_truth"]
    extension_mm = truth["tensions_n"][0] / truth["spring_rate_n_per_mm"][0]
    assert extension_mm < truth["max_spring_extension_mm"]
    assert set(run.slider_states().values()) == {State.SWITCH_ON_DISABLED}


def off_description_robot() -> CableRobotParams:
    """The robot OFF_DESCRIPTION simulates: the shipped true robot with those springs."""
    plant = apply_sets({}, OFF_DESCRIPTION)["plant"]
    return CablePlantParams.model_validate(plant).robot.to_model()


def calibration_of(robot: CableRobotParams, path: Path) -> Path:
    """A calibration file at `path` giving `robot`'s springs with the intervals a spring
    calibration of it reports (rates +-0.1 %, rest lengths +-1.5 mm)."""
    rates = tuple(k * 1e-3 for k in robot.spring_rate_n_per_m)
    rests = tuple(length * 1e3 for length in robot.rest_length_m)
    CalibratedSprings((rates[0], rates[1], rates[2]),
                      tuple((0.999 * k, 1.001 * k) for k in rates),
                      (rests[0], rests[1], rests[2]),
                      tuple((length - 1.5, length + 1.5) for length in rests)).write(path)
    return path


def planned(*sets: str) -> dict[str, SliderTrajectory]:
    """circle-tracking's plans with `sets` ([procedure] keys), made before any bus."""
    procedure = CircleTracking()
    procedure.prepare(CircleTrackingParameters.model_validate(apply_sets({}, sets)["procedure"]),
                      CableRobotDutDescription())
    return procedure.plans


def peak_extension_mm(robot: CableRobotParams, plan: SliderTrajectory) -> tuple[int, float]:
    """The spring (1-3) that `robot` extends most along `plan`, at its elastic equilibrium on
    the plan's sliders, and that extension (mm)."""
    pose = plan.poses_m[0]
    peaks = np.zeros(3)
    for l1, l2 in zip(plan.l1_m, plan.l2_m, strict=True):
        pose = forward_kinetostatics(robot, l1, l2, pose)
        peaks = np.maximum(peaks, spring_extensions(robot, l1, l2, pose))
    return int(np.argmax(peaks)) + 1, float(peaks.max() * 1e3)


def test_with_its_calibration_the_plans_keep_the_robots_springs_inside_their_range(
        short, tmp_path: Path) -> None:
    # issue 11, item 10: the plan made for the described robot takes this robot's spring 1 to
    # its 100 mm (the monitor stops it, above); made for its calibration, it keeps every spring
    # inside the range the plan asks for, extension_margin_mm (5 mm) below the maximum
    robot = off_description_robot()
    room_mm = robot.max_spring_extension_m * 1e3 - CircleTrackingParameters().extension_margin_mm
    spring, extension_mm = peak_extension_mm(robot, planned(*short)["stiff"])
    assert spring == 1 and extension_mm > room_mm
    calibration = calibration_of(robot, tmp_path / "calibration.json")
    plans = planned(*short, f"procedure.calibration_file='{calibration}'")
    for name in ("soft", "stiff"):
        assert peak_extension_mm(robot, plans[name])[1] < room_mm, name


def test_a_circle_the_calibrated_springs_cannot_hold_is_refused_before_the_bus(
        run_cable, short, tmp_path: Path, recwarn: pytest.WarningsRecorder) -> None:
    # spring 1 at half its rate: the soft plan would need it beyond its maximum extension
    weak = replace(off_description_robot(), spring_rate_n_per_m=(20.0, 65.0, 80.0))
    calibration = calibration_of(weak, tmp_path / "calibration.json")
    assert_refused_before_the_bus(
        run_cable, tmp_path, recwarn, (*short, f"procedure.calibration_file='{calibration}'"),
        f"(planned for the springs calibrated in '{calibration}')")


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
