"""External disturbance force on the cable robot's end-effector."""

from __future__ import annotations

import math
import random

from sim.plants.cable.params import DisturbanceParams


class DisturbanceForce:
    """Constant force plus a seeded first-order Gauss-Markov process per component (N).

    The random part has stationary standard deviation `random_std_n` and correlation time
    `correlation_time_s`; its exact discretisation keeps the statistics independent of the step.
    """

    __slots__ = ("_a", "_b", "_cx", "_cy", "_dt_s", "_params", "_rng", "_rx", "_ry")

    def __init__(self, params: DisturbanceParams, seed: int) -> None:
        self._params = params
        self._rng = random.Random(seed)
        self._cx, self._cy = params.constant_n
        std = params.random_std_n
        self._rx = self._rng.gauss(0.0, std) if std > 0.0 else 0.0
        self._ry = self._rng.gauss(0.0, std) if std > 0.0 else 0.0
        self._dt_s = math.nan
        self._a = self._b = 0.0

    def step(self, dt_s: float) -> tuple[float, float]:
        """Advance the random part by `dt_s` and return the force (fx, fy) (N)."""
        std = self._params.random_std_n
        if std > 0.0:
            if dt_s != self._dt_s:
                self._dt_s = dt_s
                self._a = math.exp(-dt_s / self._params.correlation_time_s)
                self._b = std * math.sqrt(1.0 - self._a * self._a)
            gauss = self._rng.gauss
            self._rx = self._a * self._rx + self._b * gauss(0.0, 1.0)
            self._ry = self._a * self._ry + self._b * gauss(0.0, 1.0)
        return self._cx + self._rx, self._cy + self._ry
