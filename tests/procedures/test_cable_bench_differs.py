"""The cable-robot procedures characterise the robot on the bench, not the one in [dut]: with a
plant-only override (the simulated robot differs from its description: springs, rest lengths,
frame, slider zeros and screws, friction, end-effector, disturbance, sensors) every figure a
run reports is on the plant's truth, a run that does not PASS says why, and a run a monitor
stops names the cable (a safety stop, the drives left disabled); none PASSes with a figure off
the truth, and none aborts for another reason (issue 11, acceptance 2; tests/procedures/
test_vsa_bench_differs.py is the VSA-HD's).

The figures and their truth:
- spring-calibration: each spring's rate and rest length against `sim_truth`, within 5 %;
- circle-tracking: each run's RMS error, and the same with its mean error removed, against
  the end-effector's true path (the plant's position at every step) minus the commanded pose,
  within 5 %; a PASS also needs the true margin of the criterion (soft minus stiff, mean error
  removed) positive;
- stiffness-modulation: each judged objective against its value of the true K at the
  perturbed configuration (`sim_truth.stiffness_checks`), within 5 % or within 1.5 times its
  measured 95 % half interval (the casters' stiction resolves K to about +-10 %, the objectives
  to +-12-21 %: the verdict is only as fine as that interval, which the run reports). On the
  shipped robot its runs FAIL, the isotropic configuration with base reconfiguration not
  measured (docs/cable-robot.md); what they measured is checked all the same.

Schedules: tests/procedures/conftest.py CABLE_SCHEDULES, with SCHEDULE_CHANGES. One cheap
case (a spring calibration) runs in the default suite, the rest under `slow`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from typing import NamedTuple

import numpy as np
import pyarrow.parquet as pq
import pytest

from protocols.cia402 import State

KINDS: dict[str, tuple[str, ...]] = {
    "spring-rates": ("plant.robot.spring_rate_n_per_m=[44.0, 58.0, 84.0]",),
    "rest-lengths": ("plant.robot.rest_length_m=[0.705, 0.696, 0.692]",),
    "vertex-offsets": ("plant.robot.vertex_offsets_m=[[0.0015, 0.0], [0.0, 0.0015], "
                       "[-0.0011, -0.0011]]",),
    "frame-size": ("plant.robot.side_distance_m=0.256",),
    "slider-zeros": ("plant.home_switches_m=[0.212, 0.180, 0.202, 0.181, 0.175, 0.180]",),
    "screw-lead": ("plant.slider.screw_lead_m=0.0081",),
    "slider-friction": ("plant.slider.friction={static_n = 6.0, coulomb_n = 5.0, "
                        "viscous_n_s_per_m = 20.0}",),
    "end-effector": ("plant.end_effector.mass_kg=0.6",
                     "plant.end_effector.friction={static_n = 0.2, coulomb_n = 0.14, "
                     "viscous_n_s_per_m = 1.5}"),
    "disturbance": ("plant.disturbance.constant_n=[0.3, -0.2]",),
    "tracker": ("plant.tracker.noise_std_m=0.0006", "plant.tracker.latency_s=0.03"),
    "force-sensor": ("plant.force_sensor.noise_std_n=0.02",),
}
"""Plant-only overrides: what a robot on the bench may bring that its description does not
say (a frame vertex or the whole frame off its drawing, slider zeros off their switches by
1 mm, 1.25 % longer screw leads, ...)."""
UNUSED = {"stiffness-modulation": {"force-sensor"}, "circle-tracking": {"force-sensor"}}
"""Kinds a procedure's run cannot see (it uses no force sensor)."""
CHEAP = {("spring-calibration", "screw-lead")}
"""The cases of the default suite."""
MONITOR_STOPS = ("cable 1 ", "cable 2 ", "cable 3 ")
"""How a monitor's reason starts (slack, over-extended): a safety stop naming the cable."""
SCHEDULE_CHANGES = {"circle-tracking": ("procedure.extension_margin_mm=10.0",)}
"""circle-tracking keeps 10 mm of room below the maximum extension besides the model's
uncertainty: at the short schedule's doubled speed the end-effector's lag takes most of the
default 5 mm already, and a robot off its description shifts its pose further; with 5 mm, half
of these kinds end at the over-extension monitor (a safe stop) before any figure."""
RUNS = ("soft", "stiff")
PROCEDURES = ("spring-calibration", "stiffness-modulation", "circle-tracking")


class Figures(NamedTuple):
    """A run's figures that the truth has: measured and true values by name, the names a PASS
    must have measured, and tolerances (relative) wider than 5 % where a figure states one."""

    measured: dict[str, float]
    truth: Mapping[str, float]
    expected: set[str]
    tolerances: dict[str, float]


def measured_values(run, names: Iterable[str]) -> dict[str, float]:
    """The values of those of `names` that the run measured."""
    measurements = run.results["measurements"]
    return {name: measurements[name]["value"] for name in names if name in measurements}


def calibration_figures(run) -> Figures:
    """spring-calibration's rates and rest lengths against `sim_truth`."""
    names = {f"{name}_{cable}" for name in ("spring_rate", "rest_length") for cable in (1, 2, 3)}
    return Figures(measured_values(run, names), run.results["sim_truth"], names, {})


def modulation_figures(run, truth_of) -> Figures:
    """stiffness-modulation's judged objectives against their values of the true K there,
    each within 5 % or 1.5 times its measured 95 % half interval (relative)."""
    measured = measured_values(run, run.results["fits"])
    truth, tolerances = {}, {}
    for key in measured:
        low, high = run.results["measurements"][key]["interval95"]
        truth[key] = truth_of.of(run.results["fits"][key])
        tolerances[key] = max(0.05, 0.75 * (high - low) / measured[key])
    return Figures(measured, truth, set(run.results["fits"]), tolerances)


def true_tracking_mm(run) -> dict[str, float]:
    """circle-tracking's RMS figures (mm) from the end-effector's true path: over the cycles
    of each followed run (the two stretches with a commanded pose in signals.parquet), the
    true position at the cycle's time minus the pose commanded for it."""
    table = pq.read_table(run.folder / "signals.parquet",
                          columns=["time_s", "commanded_x_m", "commanded_y_m"])
    time_s, x, y = (table.column(name).to_numpy() for name in table.column_names)
    commanded = np.concatenate([[0], np.isfinite(x).astype(int), [0]])
    edges = np.flatnonzero(np.diff(commanded))
    starts, stops = edges[0::2], edges[1::2]
    assert len(starts) == len(stops) == len(RUNS)
    path = run.true_path
    figures = {}
    for name, start, stop in zip(RUNS, starts, stops, strict=True):
        t = time_s[start:stop]
        error = 1e3 * np.column_stack([np.interp(t, path[:, 0], path[:, 1]) - x[start:stop],
                                       np.interp(t, path[:, 0], path[:, 2]) - y[start:stop]])
        centred = error - error.mean(axis=0)
        figures[f"rms_error_{name}"] = float(np.sqrt(np.mean(np.sum(error**2, axis=1))))
        figures[f"rms_error_{name}_offset_removed"] = float(
            np.sqrt(np.mean(np.sum(centred**2, axis=1))))
    return figures


def tracking_figures(run) -> Figures:
    """circle-tracking's RMS figures against the true path; a PASS also needs the true
    margin of its criterion positive."""
    truth = true_tracking_mm(run)
    if run.results["outcome"] == "PASS":
        assert truth["rms_error_soft_offset_removed"] > truth["rms_error_stiff_offset_removed"]
    return Figures(measured_values(run, truth), truth, set(truth), {})


def _cases() -> list[object]:
    return [pytest.param(procedure, sets, id=f"{procedure}-{kind}",
                         marks=() if (procedure, kind) in CHEAP else pytest.mark.slow)
            for procedure in PROCEDURES for kind, sets in KINDS.items()
            if kind not in UNUSED.get(procedure, set())]


@pytest.mark.parametrize(("procedure", "sets"), _cases())
def test_a_robot_that_differs_from_its_description_is_measured_or_fails_saying_so(
        run_cable, cable_schedules, modulation_truth, pass_only_on_truth: Callable[..., None],
        procedure: str, sets: tuple[str, ...]) -> None:
    run = run_cable(procedure, *cable_schedules[procedure], *SCHEDULE_CHANGES.get(procedure, ()),
                    *sets, true_path=procedure == "circle-tracking")
    reason = run.results["reason"]
    if run.results["outcome"] == "ABORTED":
        assert reason.startswith(MONITOR_STOPS), reason
        assert set(run.slider_states().values()) == {State.SWITCH_ON_DISABLED}
        return
    if procedure == "spring-calibration":
        figures = calibration_figures(run)
    elif procedure == "stiffness-modulation":
        figures = modulation_figures(run, modulation_truth(run.results))
    else:
        figures = tracking_figures(run)
    pass_only_on_truth(run.results, figures.measured, figures.truth, figures.expected,
                       figures.tolerances, whatever_the_outcome=True)
    assert set(run.slider_states().values()) == {State.SWITCH_ON_DISABLED}
