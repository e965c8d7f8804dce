"""Sensors of the VSA-HD bench: output-shaft encoder behind its gear, clamp torque sensor.

Both are seeded, so a run's readings repeat. Motor encoders are the drives' business: the
plant gives them exact shaft angles and the drive emulation quantises to its increments.
"""

from __future__ import annotations

import math
import random

from sim.plants.vsa.params import OutputEncoderConfig, TorqueSensorConfig


class OutputEncoder:
    """Quadrature encoder on the output shaft: counts = round(angle / resolution + jitter).

    Counts are zero with the link at 0 rad (the bar hanging at rest at power-up).
    """

    def __init__(self, config: OutputEncoderConfig, rng: random.Random) -> None:
        self.counts_per_link_rev = config.counts_per_rev * config.gear_ratio
        self.rad_per_count = 2.0 * math.pi / self.counts_per_link_rev
        self._noise = config.noise_std_counts
        self._rng = rng

    def counts(self, link_rad: float) -> int:
        """Encoder count at the link angle (rad)."""
        jitter = self._rng.gauss(0.0, self._noise) if self._noise else 0.0
        return math.floor(link_rad / self.rad_per_count + jitter + 0.5)

    def angle_rad(self, link_rad: float) -> float:
        """Link angle as the encoder reports it (rad)."""
        return self.counts(link_rad) * self.rad_per_count


class TorqueSensor:
    """Clamp-fixture torque sensor: true torque plus Gaussian noise, quantised."""

    def __init__(self, config: TorqueSensorConfig, rng: random.Random) -> None:
        self._resolution = config.resolution_nm
        self._noise = config.noise_std_nm
        self._rng = rng

    def read(self, torque_nm: float) -> float:
        """Reading (N m) of the true torque (N m)."""
        noisy = torque_nm + (self._rng.gauss(0.0, self._noise) if self._noise else 0.0)
        return round(noisy / self._resolution) * self._resolution
