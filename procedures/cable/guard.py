"""The cable bench's command guard: every slider set-point is checked before the bus.

A command is the six slider positions (m, planner order l1 then l2). It is refused, with a
SafetyLimitError naming the limit, when a slider leaves its travel, a step from the previous
command implies more than the slider speed limit, or the model (nominal or calibrated
`CableRobotParams`) predicts a spring extension outside (margin, max - margin): at the clamp
pose while the end-effector is clamped, else at the elastic equilibrium of the commanded
sliders, followed continuously from the previous one.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from drivers.errors import SafetyLimitError
from models.cable_point import equilibrium, spring_extensions
from models.cable_robot import CableRobotParams

Array = NDArray[np.float64]


class ExtensionGuard:
    """Checks six-slider commands against travel (m), speed (m/s) and extension limits.

    travel_m: (min, max) slider position; max_step_m: largest change of any slider between
    two consecutive commands; margin_m: distance kept from slack (0) and from the maximum
    spring extension; upper_margin_m, when larger, the distance kept from the maximum (the
    over-extension monitor's, which counts the model's uncertainty).
    """

    def __init__(self, params: CableRobotParams, travel_m: tuple[float, float],
                 max_step_m: float, margin_m: float, start_m: ArrayLike,
                 pose_guess_m: ArrayLike = (0.0, 0.0), upper_margin_m: float = 0.0) -> None:
        self.params = params
        self.travel_m = travel_m
        self.max_step_m = max_step_m
        self.extension_range_m = (margin_m, params.max_spring_extension_m
                                  - max(margin_m, upper_margin_m))
        self.clamp_m: Array | None = None
        """Clamp pose (m) while the end-effector is clamped, else None."""
        self.last_m = np.asarray(start_m, dtype=float).copy()
        self.pose_m = np.asarray(pose_guess_m, dtype=float).copy()

    def predicted_pose_m(self, sliders_m: Array) -> Array:
        """Where the model puts the end-effector (m) for the sliders (6,) (m)."""
        if self.clamp_m is not None:
            return self.clamp_m
        s = sliders_m.tolist()
        result = equilibrium(self.params, (s[0], s[1], s[2]), (s[3], s[4], s[5]),
                             (float(self.pose_m[0]), float(self.pose_m[1])))
        if not result.converged:
            raise SafetyLimitError("equilibrium residual", result.residual_n * 1e3, 1e-6, "mN")
        return np.array((result.x_m, result.y_m))

    def check(self, sliders_m: ArrayLike) -> Array:
        """Accept the command (6,) (m) or raise SafetyLimitError; returns the predicted
        extensions (3,) (m). An accepted command becomes the previous one."""
        s = np.asarray(sliders_m, dtype=float)
        low, high = self.travel_m
        for value in s:
            if not low <= value <= high:
                raise SafetyLimitError("slider position", value * 1e3, (low * 1e3, high * 1e3),
                                       "mm")
        step = float(np.max(np.abs(s - self.last_m)))
        if not step <= self.max_step_m:
            raise SafetyLimitError("slider step between commands", step * 1e3,
                                   self.max_step_m * 1e3, "mm")
        pose = self.predicted_pose_m(s)
        v = s.tolist()
        extensions = np.array(spring_extensions(self.params, (v[0], v[1], v[2]),
                                                (v[3], v[4], v[5]), float(pose[0]),
                                                float(pose[1])))
        e_low, e_high = self.extension_range_m
        for i, e in enumerate(extensions, start=1):
            if not e_low < e < e_high:
                raise SafetyLimitError(f"cable {i} spring extension", e * 1e3,
                                       (e_low * 1e3, e_high * 1e3), "mm")
        self.last_m, self.pose_m = s.copy(), pose
        return extensions
