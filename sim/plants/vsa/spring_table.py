"""Tabulated spring torque for the plant's hot path: scalar lookups in a cubic Hermite table.

The spring models (models.springs) are numpy functions; calling them per inner step would
cost more than the rest of the step. The table samples torque and stiffness once, refining
until the Hermite midpoint error is below `tolerance_nm` everywhere (so nodes crowd where the
four-bar's stiffness climbs towards its toggle), and evaluates with one bisection and a cubic.
The tabulated torque is a function of q alone, so it has a potential and the plant stays
passive. The table spans the rated range, where |torque| <= `torque_limit_nm`; beyond it the
torque continues linearly with the end stiffness.
"""

from __future__ import annotations

from bisect import bisect_right

import numpy as np
from scipy.optimize import brentq

from models.springs import SpringElement

_EDGE = 1.0 - 1e-12
"""Fraction of the travel the table may reach (the four-bar's torque is infinite at it)."""


def rated_range(spring: SpringElement, torque_limit_nm: float) -> tuple[float, float]:
    """(low, high) angles (rad) where the torque reaches -/+ `torque_limit_nm`, or the travel."""
    edge = _EDGE * spring.travel_rad

    def beyond(q: float, sign: float) -> float:
        return sign * float(spring.torque(q)) - torque_limit_nm

    high = edge if beyond(edge, 1.0) <= 0.0 else brentq(beyond, 0.0, edge, args=(1.0,),
                                                        xtol=1e-15)
    low = -edge if beyond(-edge, -1.0) <= 0.0 else brentq(beyond, -edge, 0.0, args=(-1.0,),
                                                          xtol=1e-15)
    return low, high


def refined_nodes(spring: SpringElement, low: float, high: float, tolerance_nm: float,
                  passes: int = 60) -> np.ndarray:
    """Nodes in [low, high] (rad) where the Hermite midpoint error is below `tolerance_nm`."""
    nodes = np.linspace(low, high, 65)
    for _ in range(passes):
        torque, stiffness = spring.torque(nodes), spring.stiffness(nodes)
        width = np.diff(nodes)
        middle = nodes[:-1] + 0.5 * width
        hermite = 0.5 * (torque[:-1] + torque[1:]) + width * (stiffness[:-1] - stiffness[1:]) / 8
        coarse = np.abs(hermite - spring.torque(middle)) > tolerance_nm
        if not coarse.any():
            return nodes
        nodes = np.sort(np.concatenate([nodes, middle[coarse]]))
    raise ValueError(f"spring table does not reach {tolerance_nm} N m in {passes} passes")


class SpringTable:
    """Torque (N m) of one spring element at q (rad), as a fast scalar lookup."""

    def __init__(self, spring: SpringElement, torque_limit_nm: float,
                 tolerance_nm: float = 1e-7) -> None:
        self.low_rad, self.high_rad = rated_range(spring, torque_limit_nm)
        nodes = refined_nodes(spring, self.low_rad, self.high_rad, tolerance_nm)
        torque, stiffness = spring.torque(nodes), spring.stiffness(nodes)
        width = np.diff(nodes)
        secant = np.diff(torque) / width
        square = (3.0 * secant - 2.0 * stiffness[:-1] - stiffness[1:]) / width
        cube = (stiffness[:-1] + stiffness[1:] - 2.0 * secant) / width**2
        self._nodes = nodes.tolist()
        self._cubics = list(zip(torque[:-1].tolist(), stiffness[:-1].tolist(), square.tolist(),
                                cube.tolist(), strict=True))
        self._last = len(self._cubics)
        self._low = (float(torque[0]), float(stiffness[0]))
        self._high = (float(torque[-1]), float(stiffness[-1]))

    def torque(self, q: float) -> float:
        """Spring torque (N m) at q (rad); linear beyond the rated range."""
        i = bisect_right(self._nodes, q) - 1
        if 0 <= i < self._last:
            value, slope, square, cube = self._cubics[i]
            t = q - self._nodes[i]
            return value + t * (slope + t * (square + t * cube))
        if i < 0:
            value, slope = self._low
            return value + slope * (q - self.low_rad)
        value, slope = self._high
        return value + slope * (q - self.high_rad)
