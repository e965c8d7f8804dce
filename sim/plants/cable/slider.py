"""One slider axis of the cable robot: motor shaft, ball screw and carriage with hard stops."""

from __future__ import annotations

import math

from sim.plants.cable.friction import StickSlip
from sim.plants.cable.params import SliderParams


class ScrewSlider:
    """Carriage on a rail driven through a ball screw; state in slider metres (SI).

    Position l (m) is measured from the rail's end idler; the shaft angle is
    (l - shaft_zero) * 2 pi / lead. Motor torque and the cable load act on one reflected mass.
    """

    __slots__ = ("_friction", "_high_m", "_low_m", "_params", "contact_force_n", "crashing",
                 "mass_kg", "position_m", "rad_per_m", "shaft_zero_m", "stuck", "velocity_m_s")

    def __init__(self, params: SliderParams, position_m: float, shaft_zero_m: float) -> None:
        self._params = params
        self.rad_per_m = 2.0 * math.pi / params.screw_lead_m
        self.mass_kg = params.rotor_inertia_kg_m2 * self.rad_per_m**2 + params.carriage_mass_kg
        self._friction = StickSlip(params.friction, self.mass_kg)
        self.shaft_zero_m = shaft_zero_m
        self.position_m = position_m
        self.velocity_m_s = 0.0
        self.stuck = True
        self._low_m, self._high_m = params.hard_stops_m
        self.contact_force_n = 0.0
        self.crashing = False  # contact force above the hard-stop force limit

    @property
    def shaft_inertia_kg_m2(self) -> float:
        """Total inertia seen by the motor shaft (kg m^2)."""
        return self.mass_kg / self.rad_per_m**2

    def _stop_force_n(self) -> float:
        """Force of the stop the carriage is pressing (N, + towards larger l); never pulls."""
        p = self._params
        surface_m = min(max(self.position_m, self._low_m), self._high_m)
        force = (p.hard_stop_stiffness_n_per_m * (surface_m - self.position_m)
                 - p.hard_stop_damping_n_s_per_m * self.velocity_m_s)
        return max(force, 0.0) if self.position_m < self._low_m else min(force, 0.0)

    def step(self, dt_s: float, torque_nm: float, load_n: float) -> None:
        """Advance by `dt_s` under motor torque (N m) and external load along the rail (N)."""
        force = torque_nm * self.rad_per_m + load_n
        if self._low_m <= self.position_m <= self._high_m:
            self.contact_force_n = 0.0
            self.crashing = False
        else:
            self.contact_force_n = contact = self._stop_force_n()
            self.crashing = abs(contact) > self._params.hard_stop_force_limit_n
            force += contact
        v, _, self.stuck = self._friction.step(dt_s, self.velocity_m_s, 0.0, force, 0.0,
                                               self.stuck)
        self.velocity_m_s = v
        self.position_m += v * dt_s

    def stop_energy_j(self) -> float:
        """Elastic energy stored in a compressed hard stop (J)."""
        depth_m = max(self._low_m - self.position_m, self.position_m - self._high_m, 0.0)
        return 0.5 * self._params.hard_stop_stiffness_n_per_m * depth_m**2
