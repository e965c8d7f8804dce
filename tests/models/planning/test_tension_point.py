"""The one-configuration equilibrium line and hold_pose against the vectorised tension line."""

from __future__ import annotations

import numpy as np

from models.cable_robot import CableRobotParams
from models.planning import tension_point
from models.planning.tension_line import tension_line

P = CableRobotParams()
L2 = np.array([0.10, 0.22, 0.28])
EXTENSION_RANGE = (0.002, 0.098)


def random_cases(n: int) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(l2, pose, external force) triples over the travel and the workspace centre."""
    rng = np.random.default_rng(3)
    return [(rng.uniform(*P.slider_travel_m, size=3), rng.uniform(-0.06, 0.06, size=2),
             rng.uniform(-0.5, 0.5, size=2)) for _ in range(n)]


def test_line_matches_the_vectorised_line_to_rounding() -> None:
    for l2, pose, w in random_cases(50):
        line = tension_line(P, l2, pose, w)
        point = tension_point.tension_line(P, tuple(l2), *pose, tuple(w))
        np.testing.assert_allclose(point.base_extension_m, line.base_extension_m,
                                   rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(point.direction, line.direction, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(point.l1_offset_m, line.l1_offset_m, rtol=1e-12, atol=1e-15)
        lower, upper = l2 - 0.05, l2 + 0.05
        np.testing.assert_allclose(point.feasible_range(EXTENSION_RANGE, lower, upper),
                                   line.feasible_range(EXTENSION_RANGE, lower, upper),
                                   rtol=1e-12, atol=1e-15)
        l1 = l2[::-1]
        np.testing.assert_allclose(point.nearest(l1), line.nearest(l1), rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(point.l1_m(0.03), line.l1_m(0.03), rtol=1e-12, atol=1e-15)


def test_hold_pose_is_the_nearest_feasible_point_of_the_vectorised_line() -> None:
    for l2, pose, w in random_cases(50):
        previous = np.concatenate([l2[::-1], l2])
        lower, upper = previous - 0.03, previous + 0.03
        held = tension_point.hold_pose(P, previous.tolist(), *pose, lower.tolist(),
                                       upper.tolist(), EXTENSION_RANGE, tuple(w))
        line = tension_line(P, l2, pose, w)
        a_lo, a_hi = line.feasible_range(EXTENSION_RANGE, lower[:3], upper[:3])
        if a_lo > a_hi:
            assert held is None
            continue
        assert held is not None
        expected = line.l1_m(np.clip(line.nearest(previous[:3]), a_lo, a_hi))
        np.testing.assert_allclose(held[:3], expected, rtol=1e-12, atol=1e-15)
        np.testing.assert_array_equal(held[3:], l2)


def test_hold_pose_moves_l1_onto_the_equilibrium_inside_the_box(independent_check) -> None:
    pose = np.array([0.01, -0.02])
    line = tension_line(P, L2, pose - 0.005)                       # held 5 mm away
    previous = np.concatenate([line.l1_m(0.05), L2])
    lo, hi = previous - 0.02, previous + 0.02
    held = tension_point.hold_pose(P, previous.tolist(), *pose, lo.tolist(), hi.tolist(),
                                   EXTENSION_RANGE)
    assert held is not None
    independent_check(np.array(held[:3]), np.array(held[3:]), pose)
    np.testing.assert_array_equal(held[3:], previous[3:])
    assert np.all(np.array(held) >= lo) and np.all(np.array(held) <= hi)
    assert tension_point.hold_pose(P, previous.tolist(), *pose, previous.tolist(),
                                   previous.tolist(), EXTENSION_RANGE) is None
