"""Cascaded servo loops of a drive: position P -> velocity PI -> current (torque) first order.

Called once per plant substep; plain floats throughout (hot path).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class LoopGains:
    """Controller gains in SI.

    position_kp_per_s: velocity demand (rad/s) per rad of position error.
    velocity_kp_nm_s_per_rad: torque (N m) per rad/s of velocity error.
    velocity_ki_nm_per_rad: torque (N m) per rad of integrated velocity error.
    current_time_constant_s: lag of the torque behind its demand (current loop).
    """

    position_kp_per_s: float
    velocity_kp_nm_s_per_rad: float
    velocity_ki_nm_per_rad: float
    current_time_constant_s: float = 1.0e-4

    @classmethod
    def for_inertia(cls, inertia_kg_m2: float,
                    velocity_bandwidth_hz: float = 100.0) -> LoopGains:
        """Gains for a load of `inertia_kg_m2` (kg m^2): velocity loop at the given bandwidth,
        integrator corner a quarter of it, position loop a fifth of it."""
        omega = 2.0 * math.pi * velocity_bandwidth_hz
        kp = inertia_kg_m2 * omega
        return cls(position_kp_per_s=omega / 5.0, velocity_kp_nm_s_per_rad=kp,
                   velocity_ki_nm_per_rad=kp * omega / 4.0)


class ServoLoops:
    """State of the cascade; `limit_nm` is the torque limit (0x6072 and the motor)."""

    def __init__(self, gains: LoopGains, limit_nm: float) -> None:
        self.gains = gains
        self.limit_nm = limit_nm
        self.torque_nm = 0.0
        self.demand_nm = 0.0
        self.limited = False
        self._integral_nm = 0.0
        self._kp_pos = gains.position_kp_per_s
        self._kp_vel = gains.velocity_kp_nm_s_per_rad
        self._ki_vel = gains.velocity_ki_nm_per_rad
        self._tau_s = gains.current_time_constant_s

    def reset(self) -> None:
        """Zero integrator and torque (power stage just enabled or disabled)."""
        self.torque_nm = self.demand_nm = self._integral_nm = 0.0
        self.limited = False

    def torque(self, dt_s: float, demand_nm: float) -> float:
        """Current loop: torque (N m) after `dt_s` towards the limited demand."""
        limit = self.limit_nm
        if demand_nm > limit:
            demand_nm, self.limited = limit, True
        elif demand_nm < -limit:
            demand_nm, self.limited = -limit, True
        else:
            self.limited = False
        self.demand_nm = demand_nm
        self.torque_nm += (demand_nm - self.torque_nm) * dt_s / (self._tau_s + dt_s)
        return self.torque_nm

    def torque_steps(self, dt_s: float, demand_nm: float, count: int) -> list[float]:
        """The current loop through `count` substeps of `dt_s` under one demand (N m), as
        `count` calls of torque (the same values), in one call: a cycle's torques in CST."""
        torque = self.torque(dt_s, demand_nm)
        steps = [torque]
        demand, denominator = self.demand_nm, self._tau_s + dt_s
        for _ in range(count - 1):
            torque += (demand - torque) * dt_s / denominator
            steps.append(torque)
        self.torque_nm = torque
        return steps

    def velocity(self, dt_s: float, demand_rad_s: float, velocity_rad_s: float,
                 feedforward_nm: float = 0.0) -> float:
        """Velocity PI (conditional integration against windup), then the current loop."""
        error = demand_rad_s - velocity_rad_s
        integral = self._integral_nm
        unclamped = self._kp_vel * error + integral + feedforward_nm
        limit = self.limit_nm
        if not ((unclamped >= limit and error > 0.0) or (unclamped <= -limit and error < 0.0)):
            self._integral_nm = integral + self._ki_vel * error * dt_s
        return self.torque(dt_s, unclamped)

    def position(self, dt_s: float, demand_rad: float, position_rad: float,
                 velocity_rad_s: float, feedforward_rad_s: float = 0.0,
                 feedforward_nm: float = 0.0) -> float:
        """Position P with velocity feed-forward, then the velocity and current loops."""
        demand_rad_s = self._kp_pos * (demand_rad - position_rad) + feedforward_rad_s
        return self.velocity(dt_s, demand_rad_s, velocity_rad_s, feedforward_nm)
