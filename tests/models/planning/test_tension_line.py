"""Fixed-base equilibrium line: every point on it holds the pose."""

from __future__ import annotations

import numpy as np

from models.cable_robot import CableRobotParams, cable_force, spring_extensions
from models.planning.tension_line import tension_line

P = CableRobotParams()
L2 = np.array([0.10, 0.22, 0.28])


def test_every_point_of_the_line_holds_the_pose_under_a_load() -> None:
    poses = np.random.default_rng(0).uniform(-0.06, 0.06, size=(40, 2))
    w = np.array([0.4, -0.3])
    line = tension_line(P, L2, poses, w)
    for a in (0.01, 0.03, 0.05):
        l1 = line.l1_m(np.full(len(poses), a))
        np.testing.assert_allclose(cable_force(P, l1, L2, poses) + w, 0.0, atol=1e-12)
        np.testing.assert_allclose(spring_extensions(P, l1, L2, poses),
                                   line.extensions_m(np.full(len(poses), a)), atol=1e-15)


def test_internal_tension_direction_is_positive_inside_the_pulley_triangle() -> None:
    line = tension_line(P, L2, np.zeros(2))
    assert np.all(line.direction > 0) and line.direction.max() == 1.0


def test_feasible_range_ends_on_a_limit() -> None:
    line = tension_line(P, L2, np.array([0.02, -0.01]))
    extension_range = (0.002, 0.098)
    a_lo, a_hi = line.feasible_range(extension_range, *P.slider_travel_m)
    assert a_lo < a_hi
    for a, side in ((a_lo, 0), (a_hi, 1)):
        e, l1 = line.extensions_m(a), line.l1_m(a)
        to_limits = np.concatenate([e - extension_range[0], extension_range[1] - e,
                                    l1 - P.slider_travel_m[0], P.slider_travel_m[1] - l1])
        assert to_limits.min() > -1e-12
        assert np.abs(to_limits).min() < 1e-12, f"end {side} touches no limit"


def test_feasible_range_is_empty_when_no_tension_fits() -> None:
    line = tension_line(P, np.full(3, 0.04), np.zeros(2))
    a_lo, a_hi = line.feasible_range((0.002, 0.003), *P.slider_travel_m)
    assert a_lo > a_hi
