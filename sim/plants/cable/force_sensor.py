"""In-line force sensor that an operator mounts in one cable for spring calibration."""

from __future__ import annotations

import random

from sim.plants.cable.params import ForceSensorParams


class InlineForceSensor:
    """Reads the tension (N) of the cable it is mounted in, with seeded Gaussian noise."""

    __slots__ = ("_noise_std_n", "_rng", "cable")

    def __init__(self, params: ForceSensorParams, seed: int) -> None:
        self._noise_std_n = params.noise_std_n
        self._rng = random.Random(seed)
        self.cable: int | None = None  # 0-based cable index, None when unmounted

    def read(self, tensions_n: list[float]) -> float:
        """Measured force (N): the mounted cable's tension, or only noise when unmounted."""
        true_n = 0.0 if self.cable is None else tensions_n[self.cable]
        return true_n + self._rng.gauss(0.0, self._noise_std_n)
