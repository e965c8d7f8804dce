"""Constraint margins: the one-configuration form against the vectorised one."""

from __future__ import annotations

import numpy as np

from models import cable_point
from models.cable_robot import CableRobotParams
from models.planning.config_optimiser import PlanningMode, feasible_starts
from models.planning.limits import constraint_margins, point_margins

P = CableRobotParams()


def test_point_margins_match_constraint_margins_to_rounding() -> None:
    pose = np.array([0.03, -0.02])
    w = np.array([0.3, -0.2])
    starts = feasible_starts(P, pose, 30, mode=PlanningMode.BASE_RECONFIGURATION)
    for s in starts + np.random.default_rng(0).normal(0.0, 1e-3, size=starts.shape):
        sens = cable_point.slider_sensitivities(P, tuple(s[:3]), tuple(s[3:]), *pose)
        net = (sens.cable_force_n[0] + w[0], sens.cable_force_n[1] + w[1])
        point = point_margins(P, s.tolist(), sens.extensions_m, net)
        batch = constraint_margins(P, s[:3], s[3:], pose, w)
        for field in ("travel_m", "extension_low_m", "extension_high_m",
                      "equilibrium_residual_n"):
            np.testing.assert_allclose(getattr(point, field), getattr(batch, field),
                                       rtol=1e-12, atol=1e-14)
