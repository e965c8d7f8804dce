"""Stick/slip friction for a fixed-step integrator, in one or two dimensions.

Viscous and Coulomb parts are applied implicitly: the Coulomb impulse of a step may bring the
velocity to zero but never reverses it, so there is no chattering around zero velocity. A body
at rest stays stuck while the applied force is within the static threshold.
"""

from __future__ import annotations

import math

from sim.plants.cable.params import FrictionParams


class StickSlip:
    """Friction of one body of mass `mass_kg` (kg), stepping its velocity (m/s)."""

    __slots__ = ("_coulomb_n", "_mass_kg", "_static_sq_n2", "_viscous_n_s_per_m")

    def __init__(self, params: FrictionParams, mass_kg: float) -> None:
        self._static_sq_n2 = params.static_n**2
        self._coulomb_n = params.coulomb_n
        self._viscous_n_s_per_m = params.viscous_n_s_per_m
        self._mass_kg = mass_kg

    def step(self, dt_s: float, vx: float, vy: float, fx: float, fy: float,
             stuck: bool) -> tuple[float, float, bool]:
        """Velocity (m/s) after `dt_s` under applied force (fx, fy) (N); returns (vx, vy, stuck).

        For a one-dimensional body pass vy = fy = 0.
        """
        if stuck and fx * fx + fy * fy <= self._static_sq_n2:
            return 0.0, 0.0, True
        h = dt_s / self._mass_kg
        damping = 1.0 + self._viscous_n_s_per_m * h
        tx = (vx + h * fx) / damping
        ty = (vy + h * fy) / damping
        coulomb_dv = self._coulomb_n * h / damping
        speed = math.hypot(tx, ty)
        if speed <= coulomb_dv:
            return 0.0, 0.0, True
        scale = 1.0 - coulomb_dv / speed
        return tx * scale, ty * scale, False
