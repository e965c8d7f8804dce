"""stiffness-modulation on the simulated cable robot: plans recomputed independently, the
predicted stiffness checked against the plant's truth, and a lost axis aborting safely.

Tolerances: the perturbation measurement of K is limited by the casters' stiction (0.12 N
against forces of 0.2-0.5 N) and the random disturbance, so measured K is held to 15 % of the
true K (Frobenius norm) and every judged figure (and the isotropy) to its measured 95 %
interval, widened by half the half interval; the model's own K (described springs) is within
10 %. K must be identified in at least five of the six configurations (the perturbation forces
are chosen so that they are; one that is not says which spring forbids them), whatever
optimiser path the plans took: the assertions are on physics, not on one optimiser's
configuration (issue 8, defect 9).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from procedures.cable.perturbation import axis_spread_deg, fit_stiffness
from procedures.stiffness_modulation import StiffnessModulationParameters
from protocols.cia402 import State

ROUND_WHERE_DIRECTION_PLANS = ("plant.robot.spring_rate_n_per_m=[47.38, 70.0, 60.0]",)
"""Springs 2 and 3 off their description (+27 %, -32 %): where the direction objective plans
with base reconfiguration, the true ellipse is nearly round (isotropy about 1.05), so its
major axis has no direction the perturbations could find (issue 11, item 9)."""


def relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def consistent(value: float, interval: tuple[float, float], truth: float) -> bool:
    """The value inside its 95 % interval and the truth inside it widened by half the half
    interval on each side (about 99.7 % for a normal error: six configurations' 95 %
    intervals would all cover the truth in only 74 % of seeds)."""
    low, high = interval
    margin = 0.25 * (high - low)
    return low - margin <= truth <= high + margin and low <= value <= high


def test_base_reconfiguration_reaches_isotropy_and_the_plant_confirms_the_stiffness(
        run_cable, cable_schedules, check_configuration, modulation_truth) -> None:
    run = run_cable("stiffness-modulation", *cable_schedules["stiffness-modulation"])
    truth_of = modulation_truth(run.results)
    assert run.results["outcome"] != "ABORTED", run.results["reason"]
    checks = run.results["fits"]
    assert len(checks) == 6
    planned = {key: check["objective_value"] for key, check in checks.items()}
    assert planned["isotropy_base_reconfiguration"] == pytest.approx(1.0, abs=0.01)
    assert planned["isotropy_tension_only"] > 1.05  # the fixed base cannot
    assert planned["max_stiffness_base_reconfiguration"] > planned["max_stiffness_tension_only"]
    identified = 0
    for key, check in checks.items():
        check_configuration(check["sliders_mm"], check["pose_mm"])
        verdict = run.results["measurements"].get(key)
        if not check["identified"]:  # not measured (nothing applied), and it says why
            assert verdict is None and "forbids them" in check["not_measured"], key
            assert run.results["not_measured"][key]["reason"] == check["not_measured"]
            assert not check["perturbation_forces_n"], key
            continue
        truth = truth_of.stiffness(check["measured_sliders_mm"])
        assert relative(np.array(check["predicted_k_n_per_mm"]), truth) < 0.10, key
        identified += 1
        assert len(check["perturbation_forces_n"]) >= 2, key
        assert relative(np.array(check["measured_k_n_per_mm"]), truth) < 0.15, key
        assert consistent(check["measured_isotropy"], check["measured_isotropy_ci95"],
                          truth_of.objective("isotropy", truth)), key
        if verdict is None:  # identified, but the objective not judged: it says why
            assert check["not_measured"], key
            assert run.results["not_measured"][key]["reason"] == check["not_measured"]
            continue
        # the verdict is the bench's figure, consistent with the plant's truth within its
        # interval, judged against what the plan can reach
        value, interval = check["measured_objective_value"], check["measured_objective_ci95"]
        assert verdict["value"] == value  # the bench's, not the plan's
        assert consistent(value, interval, truth_of.objective(check["objective"], truth)), key
        low, high = interval
        achievable = check["objective_value"] * (1e-6 if check["objective"] == "max-stiffness"
                                                 else 1.0)
        if check["objective"] == "isotropy":
            assert verdict["high"] == pytest.approx(1.01 * achievable + value - low)
            assert verdict["passed"] == (low <= 1.01 * achievable)
        else:
            assert verdict["low"] == pytest.approx(0.99 * achievable - (high - value))
            assert verdict["passed"] == (high >= 0.99 * achievable)
    assert identified >= 5  # K identified in most configurations, whatever the plans
    report = (run.folder / "report.html").read_text()
    assert "Stiffness modulation" in report and "data:image/svg+xml" in report
    assert set(run.slider_states().values()) == {State.SWITCH_ON_DISABLED}


def test_a_pose_outside_the_workspace_is_bad_input_before_the_bus(run_cable, tmp_path) -> None:
    from protocols.errors import BadInputError
    with pytest.raises(BadInputError, match="no slider configuration holds the pose"):
        run_cable("stiffness-modulation", "procedure.pose_mm=[400.0, 0.0]")
    assert not [p for p in tmp_path.iterdir() if p.is_dir()]


@pytest.mark.parametrize(("fault", "reason"), [
    ("silent", "the TPDOs of node 3 after SYNC"),
    ("heartbeat_stop", "node 3: heartbeat lost"),
])
def test_a_lost_axis_aborts_to_a_safe_state(run_cable, cable_schedules, fault: str,
                                            reason: str) -> None:
    run = run_cable("stiffness-modulation", *cable_schedules["stiffness-modulation"],
                    f'sim.faults=[{{ kind = "{fault}", node_id = 3, at_s = 1.0 }}]')
    assert run.code == 3 and run.results["outcome"] == "ABORTED"
    assert reason in run.results["reason"]
    states = run.slider_states()
    lost = {3} if fault == "silent" else set()  # a silent node hears no disable either
    assert {states[node] for node in states if node not in lost} == {State.SWITCH_ON_DISABLED}


def perturbed_axis_spread_deg(eigenvalues_n_per_m: tuple[float, float], seed: int) -> float:
    """The 95 % half range (deg) of the major axis fitted to perturbations as the bench gives
    them: six forces of 0.6 N 60 deg apart, each applied from rest and taken off, the settled
    poses scattered by 0.5 mm (the casters' stiction), on K with these eigenvalues (N/m)."""
    rng = np.random.default_rng(seed)
    compliance = np.diag(1.0 / np.asarray(eigenvalues_n_per_m))
    forces, poses = [np.zeros(2)], [rng.normal(0.0, 5e-4, 2)]
    for angle in np.radians(np.arange(0.0, 360.0, 60.0)):
        for force in (0.6 * np.array([math.cos(angle), math.sin(angle)]), np.zeros(2)):
            forces.append(force)
            poses.append(compliance @ force + rng.normal(0.0, 5e-4, 2))
    return axis_spread_deg(fit_stiffness(forces, poses).stiffness_draws())


def test_a_nearly_round_ellipse_has_no_direction_an_elongated_one_has() -> None:
    # what decides whether stiffness-modulation judges the alignment: the major axis's 95 %
    # half range against max_axis_uncertainty_deg, over 20 seeds of stiction scatter
    limit = StiffnessModulationParameters().max_axis_uncertainty_deg
    seeds = range(20)
    round_ = [perturbed_axis_spread_deg((100.0, 105.0), seed) > limit for seed in seeds]
    elongated = [perturbed_axis_spread_deg((100.0, 150.0), seed) > limit for seed in seeds]
    assert sum(round_) >= 16 and not any(elongated), (round_, elongated)


@pytest.mark.slow
def test_on_a_nearly_round_ellipse_the_direction_is_not_identifiable(
        run_cable, cable_schedules, modulation_truth) -> None:
    run = run_cable("stiffness-modulation", *cable_schedules["stiffness-modulation"],
                    *ROUND_WHERE_DIRECTION_PLANS)
    assert run.results["outcome"] != "PASS"
    key = "direction_base_reconfiguration"
    check = run.results["fits"][key]
    truth_of = modulation_truth(run.results)
    assert truth_of.objective("isotropy", truth_of.stiffness(check["measured_sliders_mm"])) < 1.06
    # the alignment is not declared met (nor failed): not measured, saying why
    assert key not in run.results["measurements"]
    reason = run.results["not_measured"][key]["reason"]
    assert reason == check["not_measured"], reason
    assert reason.startswith("the major axis is not identifiable: the measured ellipse is "
                             "nearly round"), reason
    assert check["measured_major_axis_ci95_half_deg"] > \
        StiffnessModulationParameters().max_axis_uncertainty_deg
    assert reason in (run.folder / "report.html").read_text()
