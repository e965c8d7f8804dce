"""Trajectories along the paper's circle: velocity-limited, raw and soft plans."""

from __future__ import annotations

import numpy as np
import pytest

from models.cable_robot import CableRobotParams
from models.planning.config_optimiser import PlanningMode, optimise_configuration
from models.planning.objectives import MaxStiffness
from models.planning.paths import circle_path
from models.planning.trajectory import (
    InfeasiblePlanError,
    SliderTrajectory,
    plan_raw,
    plan_soft,
    plan_velocity_limited,
)

P = CableRobotParams()
DT_S = 0.1                 # 360 points: one circle in 36 s
MAX_SPEED_M_S = 0.02       # 2 mm per point
ROUNDING_M = 1e-12
OBJECTIVE = MaxStiffness()


@pytest.fixture(scope="module")
def circle() -> np.ndarray:
    return circle_path()


@pytest.fixture(scope="module")
def stiff(circle) -> SliderTrajectory:
    return plan_velocity_limited(P, circle, OBJECTIVE, dt_s=DT_S, max_speed_m_s=MAX_SPEED_M_S)


@pytest.fixture(scope="module")
def soft(circle) -> SliderTrajectory:
    return plan_soft(P, circle, OBJECTIVE, dt_s=DT_S)


def test_circle_path_is_the_papers_task() -> None:
    path = circle_path(8)
    np.testing.assert_allclose(path[0], [-0.06, 0.0], atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(path, axis=1), 0.06)
    assert path[1, 1] < 0 and path[2, 0] == pytest.approx(0.0, abs=1e-15)   # counter-clockwise
    assert len(circle_path()) == 360
    np.testing.assert_allclose(circle_path(4, 0.01, (0.1, 0.2))[0], [0.09, 0.2])


def test_velocity_limited_plan_respects_the_limit_everywhere(stiff) -> None:
    steps = np.abs(np.diff(stiff.sliders_m, axis=0))
    assert steps.max() <= MAX_SPEED_M_S * DT_S + ROUNDING_M
    assert stiff.peak_speed_m_s() <= MAX_SPEED_M_S + ROUNDING_M / DT_S
    assert stiff.feasible.all() and stiff.converged.mean() > 0.95


def test_every_planned_point_is_feasible(stiff, soft, independent_check) -> None:
    for plan in (stiff, soft):
        independent_check(plan.l1_m, plan.l2_m, plan.poses_m)


def test_velocity_limited_plan_is_stiffer_than_the_soft_plan(stiff, soft) -> None:
    assert np.all(stiff.objective_values > soft.objective_values)
    assert stiff.eigenvalues_n_per_m[:, 0].mean() > soft.eigenvalues_n_per_m[:, 0].mean()


def test_first_point_is_the_multistart_optimum(circle, stiff) -> None:
    first = optimise_configuration(P, circle[0], OBJECTIVE)
    np.testing.assert_allclose(stiff.sliders_m[0], first.sliders_m)


def test_a_given_start_begins_the_plan_and_must_hold_the_first_point(circle) -> None:
    start = optimise_configuration(P, circle[0], OBJECTIVE, n_starts=1)
    plan = plan_velocity_limited(P, circle[:5], OBJECTIVE, dt_s=DT_S,
                                 max_speed_m_s=MAX_SPEED_M_S, start=start)
    np.testing.assert_array_equal(plan.sliders_m[0], start.sliders_m)
    with pytest.raises(ValueError, match="not the first path point"):
        plan_velocity_limited(P, circle[1:5], OBJECTIVE, dt_s=DT_S,
                              max_speed_m_s=MAX_SPEED_M_S, start=start)


def test_soft_plan_keeps_the_base_and_the_least_tension(soft) -> None:
    assert soft.converged.all() and soft.feasible.all() and soft.mode is PlanningMode.TENSION_ONLY
    np.testing.assert_array_equal(soft.l2_m, np.full((360, 3), 0.18))
    # the least tension: the slackest spring sits exactly at the soft extension
    np.testing.assert_allclose(soft.margins.extension_low_m, 0.020, atol=1e-12)


def test_raw_plan_jumps_where_the_limited_plan_cannot(circle) -> None:
    path = circle[::4]
    raw = plan_raw(P, path, OBJECTIVE, dt_s=4 * DT_S)
    limited = plan_velocity_limited(P, path, OBJECTIVE, dt_s=4 * DT_S,
                                    max_speed_m_s=MAX_SPEED_M_S)
    assert raw.feasible.all()
    assert raw.peak_speed_m_s() > 3 * MAX_SPEED_M_S
    assert np.all(raw.objective_values >= 0.99 * limited.objective_values)
    assert limited.objective_values.mean() >= 0.97 * raw.objective_values.mean()


def test_acceleration_limit_is_met_when_it_fits_the_travel(circle) -> None:
    plan = plan_velocity_limited(P, circle[:120], OBJECTIVE, dt_s=DT_S,
                                 max_speed_m_s=MAX_SPEED_M_S, max_accel_m_s2=0.2)
    assert plan.peak_accel_m_s2() <= 0.2 + ROUNDING_M / DT_S**2
    assert plan.max_accel_m_s2 == 0.2 and plan.kind == "velocity-limited"


def test_tension_only_plan_never_moves_the_base(circle, independent_check) -> None:
    plan = plan_velocity_limited(P, circle[:60], OBJECTIVE, dt_s=DT_S,
                                 max_speed_m_s=MAX_SPEED_M_S, mode=PlanningMode.TENSION_ONLY,
                                 base_l2_m=(0.2, 0.16, 0.22))
    np.testing.assert_array_equal(plan.l2_m, np.broadcast_to([0.2, 0.16, 0.22], (60, 3)))
    independent_check(plan.l1_m, plan.l2_m, plan.poses_m)


def test_a_velocity_limit_too_low_for_the_path_is_reported(circle) -> None:
    with pytest.raises(InfeasiblePlanError, match=r"^point \d+ at \(") as caught:
        plan_velocity_limited(P, circle[:40], OBJECTIVE, dt_s=DT_S, max_speed_m_s=0.001)
    assert 0 < caught.value.index < 40
