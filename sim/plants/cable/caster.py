"""End-effector of the cable robot: a point mass on four casters, optionally clamped."""

from __future__ import annotations

from sim.plants.cable.friction import StickSlip
from sim.plants.cable.params import EndEffectorParams


class CasterMass:
    """Planar point mass (SI) with stick/slip rolling friction; a clamp pins it in place."""

    __slots__ = ("_friction", "clamped", "mass_kg", "stuck", "vx_m_s", "vy_m_s", "x_m", "y_m")

    def __init__(self, params: EndEffectorParams, x_m: float, y_m: float) -> None:
        self.mass_kg = params.mass_kg
        self._friction = StickSlip(params.friction, params.mass_kg)
        self.x_m = x_m
        self.y_m = y_m
        self.vx_m_s = 0.0
        self.vy_m_s = 0.0
        self.stuck = True
        self.clamped = False

    def set_clamped(self, clamped: bool) -> None:
        """Pin the mass where it is (True) or free it at rest (False)."""
        self.clamped = clamped
        self.vx_m_s = 0.0
        self.vy_m_s = 0.0
        self.stuck = True

    def step(self, dt_s: float, fx_n: float, fy_n: float) -> None:
        """Advance by `dt_s` under the applied force (N) (cables plus disturbance)."""
        if self.clamped:
            return
        vx, vy, self.stuck = self._friction.step(dt_s, self.vx_m_s, self.vy_m_s, fx_n, fy_n,
                                                 self.stuck)
        self.vx_m_s = vx
        self.vy_m_s = vy
        self.x_m += vx * dt_s
        self.y_m += vy * dt_s

    def kinetic_energy_j(self) -> float:
        """Kinetic energy (J)."""
        return 0.5 * self.mass_kg * (self.vx_m_s**2 + self.vy_m_s**2)
