"""Trapezoidal point-to-point motion profile (PPM, homing moves), stepped in real time.

The profile starts from any position and velocity: a move against the current motion, or one
too short to stop in, first brakes to rest and then plans from there.
"""

from __future__ import annotations

import math


def _plan(start_rad: float, start_rad_s: float, target_rad: float, max_rad_s: float,
          accel_rad_s2: float, decel_rad_s2: float) -> list[tuple[float, float]]:
    """Constant-acceleration segments (duration s, acceleration rad/s^2) to rest at target."""
    segments: list[tuple[float, float]] = []
    x, v = start_rad, start_rad_s
    distance = target_rad - x
    stop_distance = v * abs(v) / (2.0 * decel_rad_s2)
    if v and (v * distance < 0.0 or abs(distance) <= abs(stop_distance)):
        segments.append((abs(v) / decel_rad_s2, -math.copysign(decel_rad_s2, v)))
        x, v = x + stop_distance, 0.0
        distance = target_rad - x
    if distance == 0.0:
        return segments
    sign = math.copysign(1.0, distance)
    d, u = abs(distance), abs(v)
    peak = math.sqrt((d + u * u / (2.0 * accel_rad_s2))
                     / (1.0 / (2.0 * accel_rad_s2) + 1.0 / (2.0 * decel_rad_s2)))
    if u <= max_rad_s and peak <= max_rad_s:
        segments.append(((peak - u) / accel_rad_s2, sign * accel_rad_s2))
        segments.append((peak / decel_rad_s2, -sign * decel_rad_s2))
        return segments
    cruise = max_rad_s
    if u < cruise:
        ramp_in = (cruise - u) / accel_rad_s2
        segments.append((ramp_in, sign * accel_rad_s2))
    else:
        ramp_in = (u - cruise) / decel_rad_s2
        segments.append((ramp_in, -sign * decel_rad_s2))
    ramp_in_distance = (u + cruise) / 2.0 * ramp_in
    ramp_out_distance = cruise * cruise / (2.0 * decel_rad_s2)
    segments.append((max(d - ramp_in_distance - ramp_out_distance, 0.0) / cruise, 0.0))
    segments.append((cruise / decel_rad_s2, -sign * decel_rad_s2))
    return segments


class TrapezoidProfile:
    """Position and velocity demand of one move; `advance(dt)` steps it by dt seconds."""

    def __init__(self, start_rad: float, start_rad_s: float, target_rad: float,
                 max_rad_s: float, accel_rad_s2: float, decel_rad_s2: float) -> None:
        if min(max_rad_s, accel_rad_s2, decel_rad_s2) <= 0.0:
            raise ValueError("profile velocity, acceleration and deceleration must be positive")
        self.target_rad = target_rad
        self.position_rad = start_rad
        self.velocity_rad_s = start_rad_s
        self._segments = _plan(start_rad, start_rad_s, target_rad, max_rad_s, accel_rad_s2,
                               decel_rad_s2)
        self._segment = 0
        self._left_s = self._segments[0][0] if self._segments else 0.0
        self.done = not self._segments

    def advance(self, dt_s: float) -> None:
        """Move the demand on by `dt_s` seconds."""
        segments = self._segments
        while dt_s > 0.0 and not self.done:
            accel = segments[self._segment][1]
            step = min(dt_s, self._left_s)
            v = self.velocity_rad_s
            self.position_rad += (v + 0.5 * accel * step) * step
            self.velocity_rad_s = v + accel * step
            self._left_s -= step
            dt_s -= step
            if self._left_s <= 0.0:
                self._segment += 1
                if self._segment == len(segments):
                    self.position_rad, self.velocity_rad_s, self.done = self.target_rad, 0.0, True
                else:
                    self._left_s = segments[self._segment][0]


class VelocityRamp:
    """Velocity demand ramping to `target_rad_s` (PVM, quick stop); fields may change between
    steps (a new target velocity, new ramp rates)."""

    def __init__(self, start_rad_s: float, target_rad_s: float, accel_rad_s2: float,
                 decel_rad_s2: float) -> None:
        self.velocity_rad_s = start_rad_s
        self.target_rad_s = target_rad_s
        self.accel_rad_s2 = accel_rad_s2
        self.decel_rad_s2 = decel_rad_s2

    @property
    def done(self) -> bool:
        """True once the demand has reached the target."""
        return self.velocity_rad_s == self.target_rad_s

    def advance(self, dt_s: float) -> float:
        """Step the demand by `dt_s` seconds; returns the new velocity demand (rad/s)."""
        v, target = self.velocity_rad_s, self.target_rad_s
        speeding_up = abs(target) > abs(v) and target * v >= 0.0
        rate = (self.accel_rad_s2 if speeding_up else self.decel_rad_s2) * dt_s
        v = min(v + rate, target) if target > v else max(v - rate, target)
        self.velocity_rad_s = v
        return v
