"""Configuration optimisation (paper eq. 7) for the three objectives and both modes."""

from __future__ import annotations

import numpy as np
import pytest

from models.cable_robot import (
    CableRobotParams,
    forward_kinetostatics,
    stiffness_matrix,
)
from models.planning.config_optimiser import (
    ConfigurationProblem,
    ConfigurationResult,
    InfeasiblePoseError,
    PlanningMode,
    feasible_starts,
    optimise_configuration,
    screened_starts,
)
from models.planning.limits import DEFAULT_LIMITS
from models.planning.objectives import Direction, Isotropy, MaxStiffness
from models.planning.paths import circle_path

P = CableRobotParams()
CENTRE = np.zeros(2)
OBJECTIVES = [Isotropy(), Direction((1.0, 0.0)), MaxStiffness()]
CASES = [(objective, mode, pose) for objective in OBJECTIVES for mode in PlanningMode
         for pose in (CENTRE, np.array([0.05, -0.03]))]


def case_id(case: tuple) -> str:
    objective, mode, pose = case
    return f"{objective.name}-{mode}-{pose[0]:+.2f},{pose[1]:+.2f}"


def goodness(result: ConfigurationResult) -> float:
    """A figure that grows as the configuration gets better (isotropy ratio falls to 1)."""
    if isinstance(result.objective, Isotropy):
        return -result.objective_value
    return result.objective_value


@pytest.fixture(scope="module", params=CASES, ids=case_id)
def optimised(request) -> tuple[ConfigurationResult, ConfigurationResult]:
    objective, mode, pose = request.param
    default = optimise_configuration(P, pose, objective, mode=mode)
    best_of_50 = optimise_configuration(P, pose, objective, mode=mode, n_starts=50, seed=1)
    return default, best_of_50


def test_each_optimised_point_is_within_one_percent_of_a_50_start_multistart(optimised) -> None:
    default, best = optimised
    assert default.feasible and best.feasible
    assert goodness(default) >= goodness(best) - 0.01 * abs(goodness(best))


def test_every_configuration_meets_travel_extension_and_equilibrium(optimised,
                                                                    independent_check) -> None:
    for result in optimised:
        independent_check(result.l1_m, result.l2_m, result.pose_m)
        # and the physical robot set to these sliders rests at the pose
        x = forward_kinetostatics(P, result.l1_m, result.l2_m, result.pose_m + 0.01)
        np.testing.assert_allclose(x, result.pose_m, atol=1e-8)


def test_tension_only_keeps_the_base(optimised) -> None:
    for result in optimised:
        if result.mode is PlanningMode.TENSION_ONLY:
            np.testing.assert_array_equal(result.l2_m, result.start_m[3:])


def test_base_reconfiguration_reaches_isotropy_at_the_centre_where_tension_only_cannot() -> None:
    base = optimise_configuration(P, CENTRE, Isotropy(), mode=PlanningMode.BASE_RECONFIGURATION)
    tension = optimise_configuration(P, CENTRE, Isotropy(), mode=PlanningMode.TENSION_ONLY,
                                     n_starts=50)
    assert base.feasible and tension.feasible
    assert base.objective_value < 1.01
    assert tension.objective_value > 1.01
    lam = np.linalg.eigvalsh(stiffness_matrix(P, base.l1_m, base.l2_m, CENTRE))
    assert lam[1] / lam[0] < 1.01


def test_result_echoes_its_inputs_and_stiffness() -> None:
    objective = Direction((0.0, 1.0), "minor")
    result = optimise_configuration(P, (0.01, 0.02), objective, mode=PlanningMode.TENSION_ONLY,
                                    base_l2_m=(0.15, 0.2, 0.25), n_starts=3)
    assert result.objective is objective and result.mode is PlanningMode.TENSION_ONLY
    assert result.n_starts == 3 and result.params is P
    np.testing.assert_array_equal(result.l2_m, [0.15, 0.2, 0.25])
    np.testing.assert_array_equal(result.pose_m, [0.01, 0.02])
    np.testing.assert_allclose(result.stiffness_n_per_m,
                               stiffness_matrix(P, result.l1_m, result.l2_m, result.pose_m))
    np.testing.assert_allclose(result.eigenvalues_n_per_m,
                               np.linalg.eigvalsh(result.stiffness_n_per_m))
    assert result.objective_value == pytest.approx(objective.value(result.stiffness_n_per_m))


def test_starts_hold_the_pose(independent_check) -> None:
    pose = np.array([-0.04, 0.03])
    for mode in PlanningMode:
        starts = screened_starts(P, pose, MaxStiffness(), 20, mode=mode)
        assert starts.shape == (20, 6)
        np.testing.assert_array_equal(starts[0], feasible_starts(P, pose, 1, mode=mode)[0])
        independent_check(starts[:, :3], starts[:, 3:], pose)


def test_a_pose_no_configuration_can_hold_is_refused() -> None:
    with pytest.raises(InfeasiblePoseError, match=r"\(0\.3000, 0\.0000\) m"):
        optimise_configuration(P, (0.3, 0.0), MaxStiffness())


@pytest.mark.parametrize("objective", OBJECTIVES, ids=lambda o: o.name)
def test_cost_gradient_over_the_sliders_matches_finite_differences(objective) -> None:
    """The optimiser's own one-pass evaluation: its cost is the objective's of K, its
    gradient that of finite differences of the vectorised model."""
    pose = np.array([0.02, 0.01])
    h = 1e-7
    for start in feasible_starts(P, pose, 10, mode=PlanningMode.BASE_RECONFIGURATION):
        problem = ConfigurationProblem(P, pose, objective, 6, start, np.zeros(2),
                                       DEFAULT_LIMITS)
        evaluation = problem.evaluate(start)
        cost, grad = evaluation.cost, evaluation.gradient
        k = stiffness_matrix(P, start[:3], start[3:], pose)
        assert cost == pytest.approx(float(objective.cost(k)[0]), rel=1e-12, abs=1e-15)
        for j in range(6):
            step = np.eye(6)[j] * h
            up = objective.cost(stiffness_matrix(P, start[:3] + step[:3], start[3:] + step[3:],
                                                 pose))[0]
            down = objective.cost(stiffness_matrix(P, start[:3] - step[:3],
                                                   start[3:] - step[3:], pose))[0]
            assert grad[j] == pytest.approx(float(up - down) / (2 * h), rel=1e-5, abs=1e-6)


@pytest.mark.parametrize("index", range(0, 360, 45))
def test_circle_points_are_within_one_percent_of_a_50_start_multistart(index) -> None:
    """The per-point optimisation quality of the velocity-limited circle plan (whose own
    points are box-limited): the default multistart against 50 starts."""
    pose = circle_path()[index]
    default = optimise_configuration(P, pose, MaxStiffness())
    best = optimise_configuration(P, pose, MaxStiffness(), n_starts=50, seed=1)
    assert default.feasible and best.feasible and default.converged
    assert default.objective_value >= 0.99 * best.objective_value
