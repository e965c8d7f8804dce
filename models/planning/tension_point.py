"""The fixed-base equilibrium line of ONE configuration, in plain floats: the planner's per point.

models.planning.tension_line is vectorised over leading axes; the velocity-limited planner
needs it for one configuration at a time, twice per path point, where numpy's per-call
overhead is most of its cost. These are the same equations (the least-norm tensions plus a
multiple of the internal-tension null vector of P) on Python floats, in the manner of
models.cable_point: the same results to rounding (tested against tension_line).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from models.cable_point import Floats3, pulleys
from models.cable_robot import CableRobotParams


@dataclass(frozen=True)
class PointTensionLine:
    """tension_line.TensionLine of one configuration: e(a) = base + a direction (m)."""

    base_extension_m: Floats3
    direction: Floats3           # scaled to a largest magnitude of 1
    l1_offset_m: Floats3         # l1 at zero extension, l0 - l2 - d

    def l1_m(self, a: float) -> list[float]:
        """Slider i1 positions (m) at line parameter a (m)."""
        return [e + a * n + o for e, n, o in
                zip(self.base_extension_m, self.direction, self.l1_offset_m, strict=True)]

    def nearest(self, l1_m: Sequence[float]) -> float:
        """Line parameter (m) of the point whose l1 is closest to l1_m."""
        along = sum((s - e - o) * n for s, e, n, o in
                    zip(l1_m, self.base_extension_m, self.direction, self.l1_offset_m,
                        strict=True))
        return along / sum(n * n for n in self.direction)

    def feasible_range(self, extension_range_m: tuple[float, float],
                       l1_lower_m: Sequence[float], l1_upper_m: Sequence[float]
                       ) -> tuple[float, float]:
        """[a_lo, a_hi] keeping extensions and l1 inside their ranges; empty if a_lo > a_hi."""
        a_lo, a_hi = -math.inf, math.inf
        for e, n, o, l1_lo, l1_hi in zip(self.base_extension_m, self.direction,
                                         self.l1_offset_m, l1_lower_m, l1_upper_m, strict=True):
            lower = max(extension_range_m[0], l1_lo - o)
            upper = min(extension_range_m[1], l1_hi - o)
            if n == 0.0:
                if not lower <= e <= upper:
                    return math.inf, -math.inf
                continue
            to_lower, to_upper = (lower - e) / n, (upper - e) / n
            if n < 0.0:
                to_lower, to_upper = to_upper, to_lower
            a_lo, a_hi = max(a_lo, to_lower), min(a_hi, to_upper)
        return a_lo, a_hi


def tension_line(p: CableRobotParams, l2: Floats3, x: float, y: float,
                 external_force_n: tuple[float, float] = (0.0, 0.0)) -> PointTensionLine:
    """The equilibrium line at the pose (x, y) in m for fixed base sliders l2 in m."""
    px, py = pulleys(p, l2)
    ux, uy, d = [], [], []
    for i in range(3):
        rx, ry = px[i] - x, py[i] - y
        d.append(math.sqrt(rx * rx + ry * ry))
        ux.append(rx / d[i])
        uy.append(ry / d[i])
    g00 = ux[0] * ux[0] + ux[1] * ux[1] + ux[2] * ux[2]
    g01 = ux[0] * uy[0] + ux[1] * uy[1] + ux[2] * uy[2]
    g11 = uy[0] * uy[0] + uy[1] * uy[1] + uy[2] * uy[2]
    det = g00 * g11 - g01 * g01
    wx, wy = external_force_n
    vx, vy = (g11 * wx - g01 * wy) / det, (g00 * wy - g01 * wx) / det    # (P P^T)^-1 w
    k = p.spring_rate_n_per_m
    null = [ux[(i + 1) % 3] * uy[(i + 2) % 3] - uy[(i + 1) % 3] * ux[(i + 2) % 3]
            for i in range(3)]
    scaled = [null[i] / k[i] for i in range(3)]
    largest = max(abs(n) for n in scaled)
    return PointTensionLine(
        base_extension_m=_floats3([-(ux[i] * vx + uy[i] * vy) / k[i] for i in range(3)]),
        direction=_floats3([n / largest for n in scaled]),
        l1_offset_m=_floats3([p.rest_length_m[i] - l2[i] - d[i] for i in range(3)]))


def hold_pose(p: CableRobotParams, sliders_m: Sequence[float], x: float, y: float,
              lower_m: Sequence[float], upper_m: Sequence[float],
              extension_range_m: tuple[float, float],
              external_force_n: tuple[float, float] = (0.0, 0.0)) -> list[float] | None:
    """tension_line.hold_pose of one configuration: the six sliders (m) holding (x, y) with
    the base of sliders_m and l1 nearest its l1 inside the box and extension range; None if
    no point of the line is inside them."""
    line = tension_line(p, _floats3(sliders_m[3:]), x, y, external_force_n)
    a_lo, a_hi = line.feasible_range(extension_range_m, lower_m[:3], upper_m[:3])
    if a_lo > a_hi:
        return None
    a = min(max(line.nearest(sliders_m[:3]), a_lo), a_hi)
    return [*line.l1_m(a), *sliders_m[3:]]


def _floats3(values: Sequence[float]) -> Floats3:
    return values[0], values[1], values[2]
