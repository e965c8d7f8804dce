"""stiffness-modulation on the simulated cable robot: plans recomputed independently, the
predicted stiffness checked against the plant's truth, and a lost axis aborting safely.

Tolerances: the perturbation measurement of K is limited by the casters' stiction (0.12 N
against forces of 0.2-0.5 N) and the random disturbance, so measured K is held to 15 % of the
true K (Frobenius norm) where every perturbation force could be applied and to 25 % where the
extension limits left out some directions; the model's own K (nominal springs) is within 10 %.
"""

from __future__ import annotations

import numpy as np
import pytest

from procedures.cable.rig import SLIDER_NODES
from protocols.cia402 import State

QUICK = ("procedure.settle_s=0.5", "procedure.average_s=0.5", "procedure.move_speed_mm_s=40.0")
"""Half the default settle and averaging times, faster moves between configurations."""


def true_stiffness(results: dict, sliders_mm: list[float]) -> np.ndarray:
    """The plant's true K (N/mm) noted at the perturbation of the nearest slider setting."""
    checks = results["sim_truth"]["stiffness_checks"]
    distance = [max(abs(c["slider_positions_mm"][n] - v) for n, v in zip(SLIDER_NODES, sliders_mm,
                                                                        strict=True))
                for c in checks]
    assert min(distance) < 0.01
    return np.array(checks[int(np.argmin(distance))]["stiffness_matrix_n_per_mm"])


def relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def test_base_reconfiguration_reaches_isotropy_and_the_plant_confirms_the_stiffness(
        run_cable, check_configuration) -> None:
    run = run_cable("stiffness-modulation", *QUICK)
    assert run.code == 0, run.results["reason"]
    assert run.measured("isotropy_base_reconfiguration") == pytest.approx(1.0, abs=0.01)
    assert run.measured("isotropy_tension_only") > 1.05  # the fixed base cannot
    assert run.measured("max_stiffness_base_reconfiguration") > \
        run.measured("max_stiffness_tension_only")
    checks = run.results["fits"]
    assert len(checks) == 6
    for key, check in checks.items():
        check_configuration(check["sliders_mm"], check["pose_mm"])
        truth = true_stiffness(run.results, check["measured_sliders_mm"])
        assert relative(np.array(check["predicted_k_n_per_mm"]), truth) < 0.10, key
        measured = np.array(check["measured_k_n_per_mm"])
        assert relative(measured, truth) < (0.15 if check["complete"] else 0.25), key
    assert sum(check["complete"] for check in checks.values()) >= 2
    report = (run.folder / "report.html").read_text()
    assert "Stiffness modulation" in report and "data:image/svg+xml" in report
    assert set(run.slider_states().values()) == {State.SWITCH_ON_DISABLED}


@pytest.mark.parametrize(("fault", "reason"), [
    ("silent", "the TPDOs of node 3 after SYNC"),
    ("heartbeat_stop", "node 3: heartbeat lost"),
])
def test_a_lost_axis_aborts_to_a_safe_state(run_cable, fault: str, reason: str) -> None:
    run = run_cable("stiffness-modulation", *QUICK,
                    f'sim.faults=[{{ kind = "{fault}", node_id = 3, at_s = 1.0 }}]')
    assert run.code == 3 and run.results["outcome"] == "ABORTED"
    assert reason in run.results["reason"]
    states = run.slider_states()
    lost = {3} if fault == "silent" else set()  # a silent node hears no disable either
    assert {states[node] for node in states if node not in lost} == {State.SWITCH_ON_DISABLED}
