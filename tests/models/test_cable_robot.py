"""Cable robot model: geometry, statics, stiffness, kinetostatics, sensitivities."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from models.cable_robot import (
    CableRobotParams,
    EquilibriumError,
    cable_force,
    cable_lengths,
    equilibrium,
    forward_kinetostatics,
    l1_for_extensions,
    potential_energy,
    pulley_positions,
    pulling_map,
    rail_directions,
    slider_sensitivities,
    spring_extensions,
    stiffness_matrix,
    tensions,
    vertices,
)

P = CableRobotParams()
REFERENCE = Path(__file__).parent / "data" / "cable_stiffness_reference.json"
STEP_M = 1e-6          # central differences: truncation ~1e-12 relative, rounding ~1e-10


def taut_configurations(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """n random configurations with every cable taut at a random pose near the centre."""
    rng = np.random.default_rng(seed)
    l2 = rng.uniform(0.04, 0.32, size=(n, 3))
    x = rng.uniform(-0.08, 0.08, size=(n, 2))
    return l1_for_extensions(P, l2, x, rng.uniform(0.005, 0.09, size=(n, 3))), l2, x


def central_difference(fun, x: np.ndarray) -> np.ndarray:
    """d fun / dx (..., out, 2) for fun of (..., 2) positions."""
    cols = [(fun(x + STEP_M * e) - fun(x - STEP_M * e)) / (2 * STEP_M) for e in np.eye(2)]
    return np.stack(cols, axis=-1)


def test_frame_is_equilateral_with_sides_at_the_side_distance() -> None:
    v = vertices(P)
    sides = np.linalg.norm(np.roll(v, -1, axis=0) - v, axis=-1)
    np.testing.assert_allclose(sides, 2 * np.sqrt(3) * 0.254, rtol=1e-12)
    t = rail_directions(P)
    normal_distance = np.abs(v[:, 0] * t[:, 1] - v[:, 1] * t[:, 0])
    np.testing.assert_allclose(normal_distance, 0.254, rtol=1e-12)
    turn = t[:, 0] * np.roll(t, -1, axis=0)[:, 1] - t[:, 1] * np.roll(t, -1, axis=0)[:, 0]
    assert np.all(turn > 0), "rails not counter-clockwise"


def test_pulleys_lie_on_the_rails_measured_from_their_vertex() -> None:
    l2 = np.array([0.04, 0.18, 0.32])
    np.testing.assert_allclose(np.linalg.norm(pulley_positions(P, l2) - vertices(P), axis=-1), l2)


def test_vertex_offsets_move_the_frame() -> None:
    shifted = CableRobotParams(vertex_offsets_m=((0.001, 0.0), (0.0, -0.002), (0.0, 0.0)))
    np.testing.assert_allclose(vertices(shifted) - vertices(P), shifted.vertex_offsets_m)


def test_cable_length_is_paper_eq4() -> None:
    l1, l2, x = taut_configurations(5)
    expected = l1 + l2 + np.linalg.norm(pulley_positions(P, l2) - x[:, None, :], axis=-1)
    np.testing.assert_allclose(cable_lengths(P, l1, l2, x), expected, rtol=1e-14)
    np.testing.assert_allclose(spring_extensions(P, l1, l2, x), expected - P.rest_length_m,
                               atol=1e-15)


def test_l1_for_extensions_inverts_the_extensions() -> None:
    l1, l2, x = taut_configurations(10)
    e = spring_extensions(P, l1, l2, x)
    np.testing.assert_allclose(l1_for_extensions(P, l2, x, e), l1, atol=1e-15)


def test_slack_cables_pull_nothing_and_add_no_stiffness() -> None:
    l1, l2, x = taut_configurations(1)
    slack = l1.copy()
    slack[0, 0] -= 0.2
    f = tensions(P, slack, l2, x)
    assert f[0, 0] == 0.0 and np.all(f[0, 1:] > 0)
    u = pulling_map(P, l2, x)[0]
    d = np.linalg.norm(pulley_positions(P, l2)[0] - x[0], axis=-1)
    expected = sum(P.spring_rate_n_per_m[i] * np.outer(u[:, i], u[:, i])
                   + f[0, i] / d[i] * (np.eye(2) - np.outer(u[:, i], u[:, i])) for i in (1, 2))
    np.testing.assert_allclose(stiffness_matrix(P, slack, l2, x)[0], expected, rtol=1e-13)


def test_stiffness_is_minus_the_derivative_of_the_cable_force() -> None:
    l1, l2, x = taut_configurations(200)
    numeric = -central_difference(lambda y: cable_force(P, l1, l2, y), x)
    np.testing.assert_allclose(stiffness_matrix(P, l1, l2, x), numeric, rtol=1e-7, atol=1e-6)


def test_cable_force_is_minus_the_energy_gradient() -> None:
    l1, l2, x = taut_configurations(200)
    w = np.array([0.3, -0.2])
    grad = central_difference(lambda y: potential_energy(P, l1, l2, y, w)[..., None], x)[:, 0]
    np.testing.assert_allclose(-grad, cable_force(P, l1, l2, x) + w, rtol=1e-7, atol=1e-8)


def test_stiffness_is_symmetric_positive_semidefinite() -> None:
    l1, l2, x = taut_configurations(500)
    k = stiffness_matrix(P, l1, l2, x)
    np.testing.assert_allclose(k, np.swapaxes(k, -1, -2), atol=1e-12)
    assert np.all(np.linalg.eigvalsh(k) > 0)


def test_hand_formula_for_the_symmetric_centre_configuration() -> None:
    # Equal base positions: the pulleys sit 120 deg apart about the centre, so equal tensions f
    # hold the centre and K = sum_i k_i u_i u_i^T + (3/2)(f/d) I.
    half_side = np.sqrt(3) * 0.254
    d = np.hypot(0.254, half_side - 0.18)
    f = 2.0
    k = np.asarray(P.spring_rate_n_per_m)
    l2 = np.full(3, 0.18)
    l1 = f / k + np.asarray(P.rest_length_m) - l2 - d
    u = pulling_map(P, l2, (0.0, 0.0)).T
    expected = sum(k[i] * np.outer(u[i], u[i]) for i in range(3)) + 1.5 * f / d * np.eye(2)
    np.testing.assert_allclose(cable_force(P, l1, l2, (0.0, 0.0)), 0.0, atol=1e-14)
    np.testing.assert_allclose(stiffness_matrix(P, l1, l2, (0.0, 0.0)), expected, rtol=1e-13)


def test_reference_stiffness_matrix_and_equilibrium() -> None:
    ref = json.loads(REFERENCE.read_text())
    x = forward_kinetostatics(P, ref["l1_m"], ref["l2_m"], (0.0, 0.0), tol_n=1e-12)
    np.testing.assert_allclose(x, ref["pose_m"], atol=1e-12)
    np.testing.assert_allclose(spring_extensions(P, ref["l1_m"], ref["l2_m"], ref["pose_m"]),
                               ref["extensions_m"], rtol=1e-9)
    np.testing.assert_allclose(stiffness_matrix(P, ref["l1_m"], ref["l2_m"], ref["pose_m"]),
                               ref["stiffness_n_per_m"], rtol=1e-9)


def test_forward_kinetostatics_balances_forces_for_many_poses() -> None:
    l1, l2, _ = taut_configurations(2000, seed=1)
    w = np.random.default_rng(2).uniform(-0.5, 0.5, size=(2000, 2))
    result = equilibrium(P, l1, l2, np.zeros(2), w)
    assert result.converged.all()
    assert result.iterations.max() <= 12
    net = cable_force(P, l1, l2, result.position_m) + w
    assert np.abs(net).max() < 1e-9


def test_equilibrium_is_unique_whatever_the_guess() -> None:
    # The potential energy is convex in x, so every guess descends to the same equilibrium.
    l1, l2, _ = taut_configurations(50, seed=3)
    guesses = np.random.default_rng(4).uniform(-0.15, 0.15, size=(4, 50, 2))
    x = forward_kinetostatics(P, l1, l2, guesses, tol_n=1e-11)
    np.testing.assert_allclose(x, np.broadcast_to(x[0], x.shape), atol=1e-10)


def test_equilibrium_moves_continuously_with_the_sliders() -> None:
    l1, l2, _ = taut_configurations(1, seed=5)
    sweep = l1 + np.linspace(0.0, 0.03, 301)[:, None] * np.array([1.0, -0.5, 0.2])
    x = forward_kinetostatics(P, sweep, l2, (0.0, 0.0))
    jumps = np.linalg.norm(np.diff(x, axis=0), axis=-1)
    assert jumps.max() < 3 * np.median(jumps) + 1e-9


def test_equilibrium_error_names_the_poses_that_did_not_converge() -> None:
    l1, l2, _ = taut_configurations(3, seed=9)
    with pytest.raises(EquilibriumError, match=r"^3 pose\(s\) reached no equilibrium"):
        forward_kinetostatics(P, l1, l2, (0.2, 0.2), max_iter=1)


def test_vectorised_results_equal_looped_results() -> None:
    l1, l2, x = taut_configurations(20, seed=6)
    batch = {
        "lengths": cable_lengths(P, l1, l2, x),
        "tensions": tensions(P, l1, l2, x),
        "pull": pulling_map(P, l2, x),
        "force": cable_force(P, l1, l2, x),
        "stiffness": stiffness_matrix(P, l1, l2, x),
        "energy": potential_energy(P, l1, l2, x),
        "equilibrium": forward_kinetostatics(P, l1, l2, x),
        "d_stiffness_d_l2": slider_sensitivities(P, l1, l2, x).d_stiffness_d_l2,
    }
    for i in range(len(x)):
        looped = {
            "lengths": cable_lengths(P, l1[i], l2[i], x[i]),
            "tensions": tensions(P, l1[i], l2[i], x[i]),
            "pull": pulling_map(P, l2[i], x[i]),
            "force": cable_force(P, l1[i], l2[i], x[i]),
            "stiffness": stiffness_matrix(P, l1[i], l2[i], x[i]),
            "energy": potential_energy(P, l1[i], l2[i], x[i]),
            "equilibrium": forward_kinetostatics(P, l1[i], l2[i], x[i]),
            "d_stiffness_d_l2": slider_sensitivities(P, l1[i], l2[i], x[i]).d_stiffness_d_l2,
        }
        for name, value in looped.items():
            np.testing.assert_allclose(batch[name][i], value, rtol=1e-12, atol=1e-13,
                                       err_msg=name)


def test_leading_axes_broadcast() -> None:
    l1, l2, x = taut_configurations(6, seed=7)
    grid = stiffness_matrix(P, l1.reshape(2, 3, 3), l2[0], x.reshape(2, 3, 2))
    assert grid.shape == (2, 3, 2, 2)
    np.testing.assert_allclose(grid[1, 2], stiffness_matrix(P, l1[5], l2[0], x[5]))


def test_slider_sensitivities_match_finite_differences() -> None:
    l1, l2, x = taut_configurations(100, seed=8)
    sens = slider_sensitivities(P, l1, l2, x)
    np.testing.assert_allclose(sens.stiffness_n_per_m, stiffness_matrix(P, l1, l2, x))
    for slider in range(3):
        e = np.eye(3)[slider] * STEP_M
        for moved, d_force, d_stiff in (
            (lambda s: (l1 + s, l2), sens.d_force_d_l1, sens.d_stiffness_d_l1),
            (lambda s: (l1, l2 + s), sens.d_force_d_l2, sens.d_stiffness_d_l2),
        ):
            plus, minus = moved(e), moved(-e)
            df = (cable_force(P, *plus, x) - cable_force(P, *minus, x)) / (2 * STEP_M)
            dk = (stiffness_matrix(P, *plus, x) - stiffness_matrix(P, *minus, x)) / (2 * STEP_M)
            np.testing.assert_allclose(d_force[..., slider], df, rtol=1e-6, atol=1e-6)
            np.testing.assert_allclose(d_stiff[:, slider], dk, rtol=1e-6, atol=1e-4)
        de = (spring_extensions(P, l1, l2 + e, x) - spring_extensions(P, l1, l2 - e, x))
        np.testing.assert_allclose(sens.d_extension_d_l2[:, slider], de[:, slider] / (2 * STEP_M),
                                   rtol=1e-7)
