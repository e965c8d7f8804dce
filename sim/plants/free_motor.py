"""Plant of the `single-drive` bench: free motors (rotor inertia, viscous and Coulomb friction).

Each axis is an unloaded motor shaft, optionally between two mechanical end stops (used by the
current-threshold homing methods). N axes, so a 3-drive bench exists for benchmarks.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass


@dataclass(frozen=True)
class FreeMotorParams:
    """One motor shaft: rotor inertia, friction and optional end stops."""

    inertia_kg_m2: float = 1.0e-5
    viscous_nm_s_per_rad: float = 1.0e-6
    coulomb_nm: float = 1.0e-3
    stop_low_rad: float = -math.inf
    stop_high_rad: float = math.inf

    def __post_init__(self) -> None:
        if self.inertia_kg_m2 <= 0.0:
            raise ValueError(f"rotor inertia must be positive, got {self.inertia_kg_m2} kg m^2")
        if self.stop_low_rad >= self.stop_high_rad:
            raise ValueError(f"end stops {self.stop_low_rad}..{self.stop_high_rad} rad are empty")


class FreeMotorPlant:
    """N free motor shafts integrated by semi-implicit Euler, friction as a clamped impulse.

    Coulomb friction removes at most `coulomb_nm * dt / J` of speed per step and never reverses
    it, so a shaft sticks at rest while |torque| stays below the Coulomb level. At an end stop
    the shaft stops dead (inelastic contact). Sensors: "<axis>_angle_rad",
    "<axis>_velocity_rad_s" and "<axis>_torque_nm" (the applied motor torque).
    """

    def __init__(self, params: Sequence[FreeMotorParams],
                 names: Sequence[str] | None = None) -> None:
        if not params:
            raise ValueError("a free-motor plant needs at least one axis")
        self.params = tuple(params)
        self.axes = tuple(names) if names else tuple(f"motor{i + 1}" for i in range(len(params)))
        if len(self.axes) != len(self.params):
            raise ValueError(f"{len(self.axes)} axis names for {len(self.params)} axes")
        self.time_s = 0.0
        self._position_rad = [0.0] * len(params)
        self._velocity_rad_s = [0.0] * len(params)
        self._torque_nm = [0.0] * len(params)
        self._constants = tuple(
            (i, 1.0 / p.inertia_kg_m2, p.viscous_nm_s_per_rad, p.coulomb_nm / p.inertia_kg_m2,
             p.stop_low_rad, p.stop_high_rad) for i, p in enumerate(self.params))
        self._sensors = {}
        for i, axis in enumerate(self.axes):
            self._sensors[f"{axis}_angle_rad"] = (self._position_rad, i)
            self._sensors[f"{axis}_velocity_rad_s"] = (self._velocity_rad_s, i)
            self._sensors[f"{axis}_torque_nm"] = (self._torque_nm, i)

    def axis_position_rad(self, axis: int) -> float:
        """Shaft angle of `axis` (rad)."""
        return self._position_rad[axis]

    def axis_velocity_rad_s(self, axis: int) -> float:
        """Shaft speed of `axis` (rad/s)."""
        return self._velocity_rad_s[axis]

    def step(self, dt_s: float, torques_nm: Sequence[float]) -> None:
        """Advance every shaft by `dt_s` (s) under `torques_nm` (N m, one per axis)."""
        self.advance(dt_s, [(torque,) for torque in torques_nm])

    def advance(self, dt_s: float, torque_steps_nm: Sequence[Sequence[float]]) -> None:
        """Substeps of `dt_s` (s), shaft i under torque_steps_nm[i][k] (N m) at substep k;
        the shafts are independent, so each runs all its substeps in turn."""
        x, v, tau = self._position_rad, self._velocity_rad_s, self._torque_nm
        for i, inv_j, b, coulomb_per_j, low, high in self._constants:
            xi, vi = x[i], v[i]
            friction = dt_s * coulomb_per_j
            for torque in torque_steps_nm[i]:
                vi += dt_s * (torque - b * vi) * inv_j
                if vi > friction:
                    vi -= friction
                elif vi < -friction:
                    vi += friction
                else:
                    vi = 0.0
                xi += dt_s * vi
                if xi <= low:
                    xi, vi = low, max(vi, 0.0)
                elif xi >= high:
                    xi, vi = high, min(vi, 0.0)
            x[i], v[i], tau[i] = xi, vi, torque_steps_nm[i][-1]
        time_s = self.time_s
        for _ in torque_steps_nm[0]:
            time_s += dt_s
        self.time_s = time_s

    def set_state(self, axis: int, position_rad: float, velocity_rad_s: float = 0.0) -> None:
        """Place a shaft (tests and bench set-up)."""
        self._position_rad[axis] = position_rad
        self._velocity_rad_s[axis] = velocity_rad_s

    @property
    def sensor_names(self) -> tuple[str, ...]:
        """Angle, velocity and torque of every axis: AXIS_angle_rad, ..."""
        return tuple(self._sensors)

    def axis_inertia_kg_m2(self, axis: int) -> float:
        """The rotor inertia of `axis` (kg m^2)."""
        return self.params[axis].inertia_kg_m2

    def read_sensor(self, name: str) -> float:
        """Value of sensor `name` (see the class docstring), SI."""
        try:
            values, i = self._sensors[name]
        except KeyError:
            raise KeyError(f"free-motor plant has no sensor {name!r}") from None
        return values[i]

    def operator_action(self, action: str) -> str:
        """A free motor needs no operator: every prompt is acknowledged as having nothing to do."""
        return f"free-motor plant: nothing to do for {action!r}"

    def truth(self) -> dict[str, object]:
        """True parameters and state of every axis."""
        return {
            "time_s": self.time_s,
            "axes": {axis: {**asdict(p), "position_rad": self._position_rad[i],
                            "velocity_rad_s": self._velocity_rad_s[i]}
                     for i, (axis, p) in enumerate(zip(self.axes, self.params, strict=True))},
        }
