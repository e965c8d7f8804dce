"""Kinetostatics and Cartesian stiffness of the planar elastic mobile cable robot.

Pure numpy, SI units, vectorised over leading axes. Geometry (DESIGN section 5, paper Sec. II):
an equilateral frame whose sides lie `side_distance_m` from the centre (0, 0); vertices V_1
(lower left), V_2 (lower right), V_3 (top), numbered counter-clockwise. Side i carries two sliders
on parallel rails, positions l_i1, l_i2 measured from the end idler at V_i towards V_(i+1). The
cable of side i is fixed at slider i1, runs round the end idler to the pulley of slider i2 at
p_i = V_i + l_i2 t_i and on through a series spring to the end-effector x. Its length is
rho_i = l_i1 + l_i2 + |p_i - x| (paper eq. 4) and its tension k_i (rho_i - l0_i) while positive.

The potential energy sum_i k_i max(rho_i - l0_i, 0)^2 / 2 - w.x is convex in x (each rho_i is
a norm plus a constant), so where K is positive definite the elastic equilibrium is unique: the
guess of `forward_kinetostatics` picks the continuous branch trivially and only sets the speed.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike

from models.arrays import Array, BoolArray, IntArray

_FIRST_VERTEX_ANGLE_RAD = -5.0 * np.pi / 6.0   # V_1 at -150 deg, V_2 at -30 deg, V_3 at 90 deg
_ARMIJO = 1e-4                                 # sufficient-decrease constant of the line search
_MAX_HALVINGS = 40
_ENERGY_ROUNDING = 1e-12                       # relative energy change lost in rounding


class EquilibriumError(RuntimeError):
    """Forward kinetostatics did not reach an elastic equilibrium."""


@dataclass(frozen=True)
class CableRobotParams:
    """Geometry, springs and limits of one robot (nominal, calibrated or true)."""

    side_distance_m: float = 0.254                     # centre to each side of the frame
    spring_rate_n_per_m: tuple[float, float, float] = (46.0, 55.0, 88.0)
    rest_length_m: tuple[float, float, float] = (0.700, 0.700, 0.690)
    vertex_offsets_m: tuple[tuple[float, float], ...] = ((0.0, 0.0), (0.0, 0.0), (0.0, 0.0))
    slider_travel_m: tuple[float, float] = (0.040, 0.320)
    max_spring_extension_m: float = 0.100


@dataclass(frozen=True)
class Equilibrium:
    """Outcome of forward kinetostatics for every pose of a batch."""

    position_m: Array          # (..., 2) end-effector position
    residual_n: Array          # (...,) |net force| at position_m
    iterations: IntArray       # (...,) Newton iterations used
    converged: BoolArray       # (...,) residual_n <= tolerance


@dataclass(frozen=True)
class SliderSensitivities:
    """Cable force, stiffness and extensions at a configuration with their slider derivatives.

    Derivatives are with respect to the slider positions at a fixed end-effector position, as
    the configuration optimisation needs them (eq. 7); d extension_i / d l_i1 is 1.
    """

    cable_force_n: Array                 # (..., 2) P f
    stiffness_n_per_m: Array             # (..., 2, 2) K
    extensions_m: Array                  # (..., 3) rho - l0
    d_force_d_l1: Array                  # (..., 2, 3) column i: d(P f)/d l_i1 in N/m
    d_force_d_l2: Array                  # (..., 2, 3) column i: d(P f)/d l_i2 in N/m
    d_stiffness_d_l1: Array              # (..., 3, 2, 2) dK/d l_i1 in N/m^2
    d_stiffness_d_l2: Array              # (..., 3, 2, 2) dK/d l_i2 in N/m^2
    d_extension_d_l2: Array              # (..., 3) d extension_i / d l_i2 (1 + u_i.t_i)


@lru_cache(maxsize=64)
def _frame(p: CableRobotParams) -> tuple[Array, Array]:
    """Vertices and unit rail directions, computed once per parameter set (read-only)."""
    angles = _FIRST_VERTEX_ANGLE_RAD + 2.0 * np.pi / 3.0 * np.arange(3)
    circumradius = 2.0 * p.side_distance_m
    v = circumradius * np.stack([np.cos(angles), np.sin(angles)], axis=-1)
    v = v + np.asarray(p.vertex_offsets_m, dtype=float)
    t = np.roll(v, -1, axis=0) - v
    t = t / np.linalg.norm(t, axis=-1, keepdims=True)
    v.flags.writeable = False
    t.flags.writeable = False
    return v, t


def vertices(p: CableRobotParams) -> Array:
    """Frame vertices V_i (3, 2) in m, counter-clockwise, with the geometry offsets added."""
    return _frame(p)[0]


def rail_directions(p: CableRobotParams) -> Array:
    """Unit rail directions t_i (3, 2), from V_i towards V_(i+1)."""
    return _frame(p)[1]


def pulley_positions(p: CableRobotParams, l2: ArrayLike) -> Array:
    """Pulley positions p_i = V_i + l_i2 t_i (..., 3, 2) in m for slider positions l2 (..., 3)."""
    v, t = _frame(p)
    return v + np.asarray(l2, dtype=float)[..., None] * t


def _unit_and_distance(pulleys: Array, x: Array) -> tuple[Array, Array]:
    """Unit vectors u_i from x to the pulleys (..., 3, 2) and distances d_i (..., 3) in m."""
    r = pulleys - x[..., None, :]
    d = np.sqrt(r[..., 0] ** 2 + r[..., 1] ** 2)
    return r / d[..., None], d


def _directions(p: CableRobotParams, l2: ArrayLike, x: ArrayLike) -> tuple[Array, Array]:
    """Unit vectors u_i from the end-effector to the pulleys (..., 3, 2) and distances d_i (m)."""
    return _unit_and_distance(pulley_positions(p, l2), np.asarray(x, dtype=float))


def _energy(k: Array, pulleys: Array, offset: Array, x: Array, w: Array) -> Array:
    """sum_i k_i max(offset_i + |p_i - x|, 0)^2 / 2 - w.x (...,) in J; offset = l1 + l2 - l0."""
    r = pulleys - x[..., None, :]
    e = np.maximum(offset + np.sqrt(r[..., 0] ** 2 + r[..., 1] ** 2), 0.0)
    return 0.5 * (k * e * e).sum(axis=-1) - (w * x).sum(axis=-1)


def _extensions(p: CableRobotParams, l1: ArrayLike, l2: ArrayLike, d: Array) -> Array:
    """Spring extensions rho - l0 (..., 3) in m from the slider positions and distances d."""
    return np.asarray(l1, dtype=float) + np.asarray(l2, dtype=float) + d - p.rest_length_m


def cable_lengths(p: CableRobotParams, l1: ArrayLike, l2: ArrayLike, x: ArrayLike) -> Array:
    """Total cable lengths rho_i = l_i1 + l_i2 + |p_i - x| (..., 3) in m (paper eq. 4)."""
    _, d = _directions(p, l2, x)
    return np.asarray(l1, dtype=float) + np.asarray(l2, dtype=float) + d


def spring_extensions(p: CableRobotParams, l1: ArrayLike, l2: ArrayLike, x: ArrayLike) -> Array:
    """Spring extensions rho_i - l0_i (..., 3) in m; negative means slack."""
    _, d = _directions(p, l2, x)
    return _extensions(p, l1, l2, d)


def l1_for_extensions(p: CableRobotParams, l2: ArrayLike, x: ArrayLike,
                      extensions_m: ArrayLike) -> Array:
    """Slider i1 positions (..., 3) in m giving spring extensions_m at x (eq. 4 inverted)."""
    _, d = _directions(p, l2, x)
    return (np.asarray(p.rest_length_m) + np.asarray(extensions_m, dtype=float)
            - np.asarray(l2, dtype=float) - d)


def pulling_map(p: CableRobotParams, l2: ArrayLike, x: ArrayLike) -> Array:
    """Pulling map P (..., 2, 3) whose columns are u_i = (p_i - x)/|p_i - x| (paper eq. 2)."""
    u, _ = _directions(p, l2, x)
    return np.swapaxes(u, -1, -2)


def _cables(p: CableRobotParams, l1: ArrayLike, l2: ArrayLike,
            x: ArrayLike) -> tuple[Array, Array, Array, Array]:
    """u (..., 3, 2), d (m), extensions e (m) and rates k_i of the taut cables, 0 if slack."""
    u, d = _directions(p, l2, x)
    e = _extensions(p, l1, l2, d)
    return u, d, e, np.where(e > 0.0, np.asarray(p.spring_rate_n_per_m), 0.0)


def tensions(p: CableRobotParams, l1: ArrayLike, l2: ArrayLike, x: ArrayLike) -> Array:
    """Cable tensions f_i = k_i max(rho_i - l0_i, 0) (..., 3) in N (paper eq. 3)."""
    _, _, e, k_taut = _cables(p, l1, l2, x)
    return k_taut * e


def cable_force(p: CableRobotParams, l1: ArrayLike, l2: ArrayLike, x: ArrayLike) -> Array:
    """Force P f (..., 2) in N that the cables put on the end-effector."""
    u, _, e, k_taut = _cables(p, l1, l2, x)
    return np.einsum("...i,...ij->...j", k_taut * e, u)


def _stiffness(k_taut: Array, f: Array, u: Array, d: Array) -> Array:
    """K = sum_i k_i u_i u_i^T + (f_i/d_i)(I - u_i u_i^T) (..., 2, 2) in N/m (paper eq. 6)."""
    g = f / d
    uu = u[..., :, None] * u[..., None, :]
    return (np.einsum("...i,...ijk->...jk", k_taut - g, uu)
            + g.sum(axis=-1)[..., None, None] * np.eye(2))


def stiffness_matrix(p: CableRobotParams, l1: ArrayLike, l2: ArrayLike, x: ArrayLike) -> Array:
    """Cartesian stiffness K = -d(P f)/dx (..., 2, 2) in N/m; slack cables add nothing."""
    u, d, e, k_taut = _cables(p, l1, l2, x)
    return _stiffness(k_taut, k_taut * e, u, d)


def potential_energy(p: CableRobotParams, l1: ArrayLike, l2: ArrayLike, x: ArrayLike,
                     external_force_n: ArrayLike = (0.0, 0.0)) -> Array:
    """Elastic energy of the springs minus the work of the external force (...,) in J."""
    offset = np.asarray(l1, dtype=float) + np.asarray(l2, dtype=float) - p.rest_length_m
    return _energy(np.asarray(p.spring_rate_n_per_m), pulley_positions(p, l2), offset,
                   np.asarray(x, dtype=float), np.asarray(external_force_n, dtype=float))


def slider_sensitivities(p: CableRobotParams, l1: ArrayLike, l2: ArrayLike,
                         x: ArrayLike) -> SliderSensitivities:
    """Force, stiffness, extensions and their analytic slider derivatives at fixed x."""
    u, d, e, k_taut = _cables(p, l1, l2, x)
    f = k_taut * e
    g = f / d
    t = rail_directions(p)
    u_dot_t = np.einsum("...ij,ij->...i", u, t)
    # du_i/dl_i2 = (I - u u^T) t / d
    du = (t - u_dot_t[..., None] * u) / d[..., None]
    de_dl2 = 1.0 + u_dot_t
    projector = np.eye(2) - u[..., :, None] * u[..., None, :]
    sym_du_u = du[..., :, None] * u[..., None, :] + u[..., :, None] * du[..., None, :]
    dg_dl2 = (k_taut * de_dl2 - g * u_dot_t) / d
    dk_dl1 = (k_taut / d)[..., None, None] * projector
    dk_dl2 = dg_dl2[..., None, None] * projector + (k_taut - g)[..., None, None] * sym_du_u
    df_dl1 = k_taut[..., None] * u
    df_dl2 = (k_taut * de_dl2)[..., None] * u + f[..., None] * du
    return SliderSensitivities(
        cable_force_n=np.einsum("...i,...ij->...j", f, u),
        stiffness_n_per_m=_stiffness(k_taut, f, u, d),
        extensions_m=e,
        d_force_d_l1=np.swapaxes(df_dl1, -1, -2),
        d_force_d_l2=np.swapaxes(df_dl2, -1, -2),
        d_stiffness_d_l1=dk_dl1,
        d_stiffness_d_l2=dk_dl2,
        d_extension_d_l2=de_dl2,
    )


def _newton_step(k: Array, force: Array) -> Array:
    """Solve (K + mu I) dx = force for 2x2 K (n, 2, 2); mu keeps slack directions bounded."""
    mu = 1e-9 * (k[:, 0, 0] + k[:, 1, 1]) + 1e-12
    a = k[:, 0, 0] + mu
    b = k[:, 0, 1]
    c = k[:, 1, 1] + mu
    det = a * c - b * b
    return np.stack([c * force[:, 0] - b * force[:, 1], a * force[:, 1] - b * force[:, 0]],
                    axis=-1) / det[:, None]


def equilibrium(p: CableRobotParams, l1: ArrayLike, l2: ArrayLike, x_guess: ArrayLike,
                external_force_n: ArrayLike = (0.0, 0.0), *, tol_n: float = 1e-9,
                max_iter: int = 50) -> Equilibrium:
    """Elastic equilibrium P f + w = 0 by Newton on the energy gradient, K as Hessian.

    A backtracking (Armijo) line search on the potential energy makes every step descend, so
    the solver moves continuously downhill from x_guess (m). Converged poses leave the active
    set, so a batch costs about what its slowest pose costs. tol_n bounds |P f + w| in N.
    """
    l1 = np.asarray(l1, dtype=float)
    l2 = np.asarray(l2, dtype=float)
    x0 = np.asarray(x_guess, dtype=float)
    w0 = np.asarray(external_force_n, dtype=float)
    shape = np.broadcast_shapes(l1.shape[:-1], l2.shape[:-1], x0.shape[:-1], w0.shape[:-1])
    n = int(np.prod(shape))
    l2f = np.broadcast_to(l2, (*shape, 3)).reshape(n, 3)
    pulleys = pulley_positions(p, l2f)                      # fixed during the solve
    offset = np.broadcast_to(l1, (*shape, 3)).reshape(n, 3) + l2f - p.rest_length_m
    wf = np.broadcast_to(w0, (*shape, 2)).reshape(n, 2)
    x = np.broadcast_to(x0, (*shape, 2)).reshape(n, 2).copy()
    k = np.asarray(p.spring_rate_n_per_m)
    residual = np.full(n, np.inf)
    iterations = np.zeros(n, dtype=int)
    active = np.arange(n)
    for _ in range(max_iter + 1):
        ap, ao, aw, ax = pulleys[active], offset[active], wf[active], x[active]
        u, d = _unit_and_distance(ap, ax)
        e = ao + d
        k_taut = np.where(e > 0.0, k, 0.0)
        f = k_taut * e
        net = np.einsum("...i,...ij->...j", f, u) + aw
        residual[active] = np.hypot(net[:, 0], net[:, 1])
        keep = (residual[active] > tol_n) & (iterations[active] < max_iter)
        active, net = active[keep], net[keep]
        ap, ao, aw, ax = ap[keep], ao[keep], aw[keep], ax[keep]
        if active.size == 0:
            break
        step = _newton_step(_stiffness(k_taut[keep], f[keep], u[keep], d[keep]), net)
        x[active] = _line_search(k, ap, ao, aw, ax, step, net)
        iterations[active] += 1
    return Equilibrium(position_m=x.reshape(*shape, 2), residual_n=residual.reshape(shape),
                       iterations=iterations.reshape(shape),
                       converged=(residual <= tol_n).reshape(shape))


def _line_search(k: Array, pulleys: Array, offset: Array, w: Array, x: Array, step: Array,
                 net_force: Array) -> Array:
    """Backtrack along step until the energy drops enough (Armijo); returns the new positions."""
    energy0 = _energy(k, pulleys, offset, x, w)
    slope = -np.einsum("ij,ij->i", net_force, step)        # gradient . step, negative
    slack = _ENERGY_ROUNDING * np.abs(energy0)              # near the solution rounding wins
    scale = np.ones(len(x))
    todo = np.arange(len(x))
    for _ in range(_MAX_HALVINGS):
        trial = x[todo] + scale[todo, None] * step[todo]
        energy = _energy(k, pulleys[todo], offset[todo], trial, w[todo])
        bad = energy > energy0[todo] + _ARMIJO * scale[todo] * slope[todo] + slack[todo]
        todo = todo[bad]
        if todo.size == 0:
            break
        scale[todo] *= 0.5
    return x + scale[:, None] * step


def forward_kinetostatics(p: CableRobotParams, l1: ArrayLike, l2: ArrayLike,
                          x_guess: ArrayLike, external_force_n: ArrayLike = (0.0, 0.0), *,
                          tol_n: float = 1e-9, max_iter: int = 50) -> Array:
    """End-effector equilibrium position (..., 2) in m; raises EquilibriumError if any fails."""
    result = equilibrium(p, l1, l2, x_guess, external_force_n, tol_n=tol_n, max_iter=max_iter)
    failed = int(np.count_nonzero(~result.converged))
    if failed:
        worst = float(np.max(result.residual_n))
        raise EquilibriumError(f"{failed} pose(s) reached no equilibrium "
                               f"(worst residual {worst:.3g} N > {tol_n:.3g} N)")
    return result.position_m
