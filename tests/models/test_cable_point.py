"""The one-configuration fast paths agree with the vectorised model to rounding."""

from __future__ import annotations

import numpy as np
import pytest

from models import cable_point
from models.cable_robot import (
    CableRobotParams,
    equilibrium,
    l1_for_extensions,
    pulling_map,
    slider_sensitivities,
    spring_extensions,
    tensions,
)

ROBOTS = (CableRobotParams(),
          CableRobotParams(spring_rate_n_per_m=(40.0, 65.0, 80.0),
                           rest_length_m=(0.695, 0.706, 0.694),
                           vertex_offsets_m=((0.002, -0.001), (-0.003, 0.0), (0.001, 0.002))))


def configurations(p: CableRobotParams, n: int, seed: int
                   ) -> list[tuple[tuple[float, ...], tuple[float, ...], tuple[float, float]]]:
    """n (l1, l2, pose guess): taut, some cables nearly or fully slack, poses off-centre."""
    rng = np.random.default_rng(seed)
    l2 = rng.uniform(*p.slider_travel_m, size=(n, 3))
    x = rng.uniform(-0.08, 0.08, size=(n, 2))
    l1 = l1_for_extensions(p, l2, x, rng.uniform(-0.01, 0.09, size=(n, 3)))
    guess = x + rng.normal(scale=0.01, size=(n, 2))
    return [(tuple(a), tuple(b), (float(g[0]), float(g[1]))) for a, b, g in zip(l1, l2, guess,
                                                                              strict=True)]


@pytest.mark.parametrize("robot", ROBOTS)
def test_cable_state_and_extensions_match_the_vectorised_model(robot: CableRobotParams) -> None:
    for l1, l2, (x, y) in configurations(robot, 200, 1):
        f, ux, uy = cable_point.cable_state(robot, l1, l2, x, y)
        np.testing.assert_allclose(f, tensions(robot, l1, l2, (x, y)), rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose([ux, uy], pulling_map(robot, l2, (x, y)), rtol=1e-13,
                                   atol=1e-15)
        np.testing.assert_allclose(cable_point.spring_extensions(robot, l1, l2, x, y),
                                   spring_extensions(robot, l1, l2, (x, y)), atol=1e-15)


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("force_n", [(0.0, 0.0), (0.4, -0.3)])
def test_equilibrium_matches_the_vectorised_solver(robot: CableRobotParams,
                                                   force_n: tuple[float, float]) -> None:
    solved = 0
    for l1, l2, guess in configurations(robot, 200, 2):
        fast = cable_point.equilibrium(robot, l1, l2, guess, force_n)
        reference = equilibrium(robot, l1, l2, guess, force_n)
        assert fast.converged == bool(reference.converged)
        assert fast.iterations == int(reference.iterations)
        if fast.converged:
            solved += 1
            np.testing.assert_allclose((fast.x_m, fast.y_m), reference.position_m, atol=1e-12)
            assert fast.residual_n <= 1e-9
    assert solved > 150


def test_slack_cables_hold_nothing_until_a_load_makes_them_taut() -> None:
    robot = CableRobotParams()
    l2 = (0.18, 0.18, 0.18)
    l1 = tuple(float(v) for v in l1_for_extensions(robot, l2, (0.0, 0.0), (-0.05,) * 3))
    unloaded = cable_point.equilibrium(robot, l1, l2, (0.01, 0.02))
    assert (unloaded.x_m, unloaded.y_m, unloaded.iterations) == (0.01, 0.02, 0)
    assert unloaded.converged and unloaded.residual_n == 0.0
    loaded = cable_point.equilibrium(robot, l1, l2, (0.0, 0.0), (0.1, 0.0))
    assert loaded.converged and loaded.x_m > 0.05  # pulled out until the cables took 0.1 N
    f, ux, uy = cable_point.cable_state(robot, l1, l2, loaded.x_m, loaded.y_m)
    assert sum(fi * u for fi, u in zip(f, ux, strict=True)) == pytest.approx(-0.1, abs=1e-9)
    assert sum(fi * u for fi, u in zip(f, uy, strict=True)) == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("robot", ROBOTS)
def test_slider_sensitivities_match_the_vectorised_model(robot: CableRobotParams) -> None:
    for l1, l2, (x, y) in configurations(robot, 100, 3):
        fast = cable_point.slider_sensitivities(robot, l1, l2, x, y)
        ref = slider_sensitivities(robot, l1, l2, (x, y))
        k00, k01, k11 = fast.stiffness
        close = {"rtol": 1e-12, "atol": 1e-10}
        np.testing.assert_allclose([[k00, k01], [k01, k11]], ref.stiffness_n_per_m, **close)
        np.testing.assert_allclose(fast.cable_force_n, ref.cable_force_n, **close)
        np.testing.assert_allclose(fast.extensions_m, ref.extensions_m, **close)
        np.testing.assert_allclose(np.transpose(fast.d_force_d_l1), ref.d_force_d_l1, **close)
        np.testing.assert_allclose(np.transpose(fast.d_force_d_l2), ref.d_force_d_l2, **close)
        for fast_dk, ref_dk in ((fast.d_k_d_l1, ref.d_stiffness_d_l1),
                                (fast.d_k_d_l2, ref.d_stiffness_d_l2)):
            np.testing.assert_allclose(fast_dk, ref_dk[:, [0, 0, 1], [0, 1, 1]], **close)
        np.testing.assert_allclose(fast.d_extension_d_l2, ref.d_extension_d_l2, **close)
