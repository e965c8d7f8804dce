"""The cable robot's kinetostatics for ONE configuration, in plain floats: what runs every cycle.

models.cable_robot is vectorised over leading axes; on one configuration (3 cables, a 2-D
pose) numpy's per-call overhead is most of its cost. The simulated plant (every substep) and
the master's extension guard (every command) need exactly one configuration, so these are
the same equations (paper eqs. 2-6) and the same Newton solver with its Armijo line search
as `cable_robot.equilibrium`, on Python floats: the same results to rounding (tested against
the vectorised functions), several times faster.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

from models.cable_robot import _ARMIJO, _ENERGY_ROUNDING, _MAX_HALVINGS, CableRobotParams, _frame

Floats3 = tuple[float, float, float]


@dataclass(frozen=True)
class PointEquilibrium:
    """Forward kinetostatics of one configuration."""

    x_m: float
    y_m: float
    residual_n: float
    """|P f + w| at (x_m, y_m) (N)."""
    iterations: int
    converged: bool


@lru_cache(maxsize=64)
def _rails(p: CableRobotParams) -> tuple[tuple[float, float, float, float], ...]:
    """(V_ix, V_iy, t_ix, t_iy) per side (m; unit rail direction), once per parameter set."""
    v, t = _frame(p)
    return tuple((float(v[i, 0]), float(v[i, 1]), float(t[i, 0]), float(t[i, 1]))
                 for i in range(3))


def pulleys(p: CableRobotParams, l2: Floats3) -> tuple[list[float], list[float]]:
    """Pulley positions p_i = V_i + l_i2 t_i: (x coordinates, y coordinates) in m."""
    px, py = [], []
    for (vx, vy, tx, ty), s in zip(_rails(p), l2, strict=True):
        px.append(vx + s * tx)
        py.append(vy + s * ty)
    return px, py


def cable_state(p: CableRobotParams, l1: Floats3, l2: Floats3, x: float, y: float
                ) -> tuple[list[float], list[float], list[float]]:
    """Tensions f_i (N, 0 when slack) and unit vectors u_i from the end-effector (x, y) (m)
    towards the pulleys: (tensions, u_x, u_y)."""
    px, py = pulleys(p, l2)
    tensions, ux, uy = [], [], []
    for i in range(3):
        rx, ry = px[i] - x, py[i] - y
        d = math.sqrt(rx * rx + ry * ry)
        e = l1[i] + l2[i] + d - p.rest_length_m[i]
        tensions.append(p.spring_rate_n_per_m[i] * e if e > 0.0 else 0.0)
        ux.append(rx / d)
        uy.append(ry / d)
    return tensions, ux, uy


def spring_extensions(p: CableRobotParams, l1: Floats3, l2: Floats3, x: float, y: float
                      ) -> list[float]:
    """Spring extensions rho_i - l0_i (m) at the pose (x, y) (m); negative means slack."""
    px, py = pulleys(p, l2)
    return [l1[i] + l2[i] + math.hypot(px[i] - x, py[i] - y) - p.rest_length_m[i]
            for i in range(3)]


def _energy(k: Floats3, px: list[float], py: list[float], offset: list[float], x: float,
            y: float, wx: float, wy: float) -> float:
    """sum_i k_i max(offset_i + |p_i - x|, 0)^2 / 2 - w.x (J)."""
    total = 0.0
    for i in range(3):
        rx, ry = px[i] - x, py[i] - y
        e = offset[i] + math.sqrt(rx * rx + ry * ry)
        if e > 0.0:
            total += k[i] * e * e
    return 0.5 * total - (wx * x + wy * y)


def equilibrium(p: CableRobotParams, l1: Floats3, l2: Floats3, x_guess: tuple[float, float],
                external_force_n: tuple[float, float] = (0.0, 0.0), *, tol_n: float = 1e-9,
                max_iter: int = 50) -> PointEquilibrium:
    """Elastic equilibrium P f + w = 0 of one configuration (m, N): Newton on the energy
    gradient with K as Hessian and a backtracking line search, as cable_robot.equilibrium."""
    px, py = pulleys(p, l2)
    k = p.spring_rate_n_per_m
    offset = [l1[i] + l2[i] - p.rest_length_m[i] for i in range(3)]
    wx, wy = external_force_n
    x, y = x_guess
    iterations = 0
    while True:
        netx, nety, k00, k01, k11, g_sum = wx, wy, 0.0, 0.0, 0.0, 0.0
        for i in range(3):
            rx, ry = px[i] - x, py[i] - y
            d = math.sqrt(rx * rx + ry * ry)
            ux, uy = rx / d, ry / d
            e = offset[i] + d
            if e > 0.0:
                f = k[i] * e
                g = f / d
                netx += f * ux
                nety += f * uy
                k00 += (k[i] - g) * ux * ux
                k01 += (k[i] - g) * ux * uy
                k11 += (k[i] - g) * uy * uy
                g_sum += g
        residual = math.hypot(netx, nety)
        if not (residual > tol_n and iterations < max_iter):
            return PointEquilibrium(x, y, residual, iterations, residual <= tol_n)
        k00 += g_sum
        k11 += g_sum
        mu = 1e-9 * (k00 + k11) + 1e-12
        a, c = k00 + mu, k11 + mu
        det = a * c - k01 * k01
        sx, sy = (c * netx - k01 * nety) / det, (a * nety - k01 * netx) / det
        energy0 = _energy(k, px, py, offset, x, y, wx, wy)
        slope = -(netx * sx + nety * sy)
        slack = _ENERGY_ROUNDING * abs(energy0)
        scale = 1.0
        for _ in range(_MAX_HALVINGS):
            energy = _energy(k, px, py, offset, x + scale * sx, y + scale * sy, wx, wy)
            if not energy > energy0 + _ARMIJO * scale * slope + slack:
                break
            scale *= 0.5
        x, y = x + scale * sx, y + scale * sy
        iterations += 1


@dataclass(frozen=True)
class PointSensitivities:
    """cable_robot.SliderSensitivities of one configuration, in plain floats.

    K = [[k00, k01], [k01, k11]] (N/m); per cable i: d_k_d_l1[i], d_k_d_l2[i] as
    (dk00, dk01, dk11) (N/m^2); d_force_d_l1[i], d_force_d_l2[i] as (dFx, dFy) (N/m).
    """

    cable_force_n: tuple[float, float]
    stiffness: tuple[float, float, float]
    extensions_m: list[float]
    d_force_d_l1: list[tuple[float, float]]
    d_force_d_l2: list[tuple[float, float]]
    d_k_d_l1: list[tuple[float, float, float]]
    d_k_d_l2: list[tuple[float, float, float]]
    d_extension_d_l2: list[float]


def slider_sensitivities(p: CableRobotParams, l1: Floats3, l2: Floats3, x: float, y: float
                         ) -> PointSensitivities:
    """Force, stiffness, extensions and their slider derivatives at the fixed pose (x, y) (m),
    the equations of cable_robot.slider_sensitivities on one configuration."""
    fx = fy = k00 = k01 = k11 = g_sum = 0.0
    extensions, de_dl2 = [], []
    df_dl1, df_dl2, dk_dl1, dk_dl2 = [], [], [], []
    for i, (vx, vy, tx, ty) in enumerate(_rails(p)):
        rx, ry = vx + l2[i] * tx - x, vy + l2[i] * ty - y
        d = math.sqrt(rx * rx + ry * ry)
        ux, uy = rx / d, ry / d
        e = l1[i] + l2[i] + d - p.rest_length_m[i]
        k = p.spring_rate_n_per_m[i] if e > 0.0 else 0.0
        f = k * e
        g = f / d
        u_dot_t = ux * tx + uy * ty
        dux, duy = (tx - u_dot_t * ux) / d, (ty - u_dot_t * uy) / d
        p00, p01, p11 = 1.0 - ux * ux, -ux * uy, 1.0 - uy * uy
        dg_dl2 = (k * (1.0 + u_dot_t) - g * u_dot_t) / d
        kg = k - g
        fx += f * ux
        fy += f * uy
        k00 += kg * ux * ux
        k01 += kg * ux * uy
        k11 += kg * uy * uy
        g_sum += g
        extensions.append(e)
        de_dl2.append(1.0 + u_dot_t)
        df_dl1.append((k * ux, k * uy))
        df_dl2.append((k * (1.0 + u_dot_t) * ux + f * dux, k * (1.0 + u_dot_t) * uy + f * duy))
        dk_dl1.append((k / d * p00, k / d * p01, k / d * p11))
        dk_dl2.append((dg_dl2 * p00 + kg * 2.0 * dux * ux,
                       dg_dl2 * p01 + kg * (dux * uy + ux * duy),
                       dg_dl2 * p11 + kg * 2.0 * duy * uy))
    return PointSensitivities((fx, fy), (k00 + g_sum, k01, k11 + g_sum), extensions, df_dl1,
                              df_dl2, dk_dl1, dk_dl2, de_dl2)
