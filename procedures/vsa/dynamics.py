"""The link's torque balance from a recorded sweep, filtered so that nothing is neglected.

With ideal harmonic drives the motor torques and rotor inertias drop out of the link's balance
(eliminate them with the c and f2 node equations; the nodes' own inertias are negligible), so
along any motion

    load_torque(th1, th2, q) + c_d q' = G(q) - J q''

where load_torque is the spring model (models.vsa), G the gravity torque of bar and
test mass, J the link inertia and c_d the link damping. Differentiating the quantised encoder
twice would be noise; instead both sides go through one Gaussian low-pass L of width
`sigma_s`, and L(q'), L(q'') are exact discrete convolutions of q with the kernel's central
first and second differences. The filtered balance holds as exactly as the unfiltered one,
so the sweep need not be slow for its data to count as static: its dynamics are accounted
for, not assumed away. Everything is "valid"-mode (no edge effects): a filtered series is
shorter than its input by the kernel length less one, and `trim` aligns raw samples with it.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from models import vsa


@dataclass(frozen=True)
class GaussianFilter:
    """Gaussian low-pass of standard deviation `sigma_s` (s) at the sample period `dt_s` (s),
    truncated at four standard deviations, with its exact derivative kernels."""

    sigma_s: float
    dt_s: float

    @cached_property
    def _kernels(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.arange(-4.0 * self.sigma_s, 4.0 * self.sigma_s + 0.5 * self.dt_s, self.dt_s)
        h = np.exp(-0.5 * (t / self.sigma_s) ** 2)
        h /= h.sum()
        dt = self.dt_s
        return (np.pad(h, 1), np.convolve(h, [0.5 / dt, 0.0, -0.5 / dt]),
                np.convolve(h, [1.0 / dt**2, -2.0 / dt**2, 1.0 / dt**2]))

    @property
    def half_width(self) -> int:
        """Samples the filter drops at each end."""
        return (len(self._kernels[0]) - 1) // 2

    def smooth(self, x: np.ndarray) -> np.ndarray:
        """L(x), same unit as x."""
        return np.convolve(x, self._kernels[0], mode="valid")

    def rate(self, x: np.ndarray) -> np.ndarray:
        """L(dx/dt), unit of x per s."""
        return np.convolve(x, self._kernels[1], mode="valid")

    def acceleration(self, x: np.ndarray) -> np.ndarray:
        """L(d2x/dt2), unit of x per s^2."""
        return np.convolve(x, self._kernels[2], mode="valid")

    def trim(self, x: np.ndarray) -> np.ndarray:
        """Raw samples aligned with the filtered ones."""
        k = self.half_width
        return x[k:len(x) - k]


@dataclass(frozen=True)
class LinkLoadModel:
    """What the procedure knows of the link's load: the test load and the link inertia."""

    load: vsa.LinkLoad
    hub_inertia_kg_m2: float
    mass_hung: bool = True

    @property
    def inertia_kg_m2(self) -> float:
        """Link inertia (kg m^2), models.vsa.LinkLoad.inertia_kg_m2."""
        return self.load.inertia_kg_m2(self.hub_inertia_kg_m2, self.mass_hung)


@dataclass(frozen=True)
class FilteredSweep:
    """One recorded sweep at preset `preset_rad`, raw and filtered (SI).

    th1_rad, th2_rad, link_rad: raw samples (for the spring model inside L), and
    raw_deflection_rad = q - q0 with q0 the described model's exact unloaded link angle; the
    rest are aligned filtered series: link_rate_rad_s = L(q'), known_torque_nm = L(G) - J
    L(q''), deflection_rad = L(q - q0).
    """

    preset_rad: float
    th1_rad: np.ndarray
    th2_rad: np.ndarray
    link_rad: np.ndarray
    link_rate_rad_s: np.ndarray
    known_torque_nm: np.ndarray
    deflection_rad: np.ndarray
    raw_deflection_rad: np.ndarray


def filter_sweep(filt: GaussianFilter, link_load: LinkLoadModel, nominal: vsa.VsaParams,
                 preset_rad: float, th1_rad: np.ndarray, th2_rad: np.ndarray,
                 link_rad: np.ndarray) -> FilteredSweep:
    """The filtered torque balance of one sweep (module docstring); angles in rad."""
    gravity = vsa.gravity_torque(link_load.load, link_rad, link_load.mass_hung)
    known = filt.smooth(gravity) - link_load.inertia_kg_m2 * filt.acceleration(link_rad)
    deflection = link_rad - vsa.unloaded_link_angle(nominal, th1_rad, th2_rad)
    return FilteredSweep(preset_rad, th1_rad, th2_rad, link_rad, filt.rate(link_rad), known,
                         filt.smooth(deflection), deflection)
