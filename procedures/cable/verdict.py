"""How a stiffness objective measured on the cable bench is judged: against what the planning
model achieves there, with the measurement's own uncertainty.

The planner's value is what its model (described or calibrated springs) can reach at the pose
within the limits: the isotropy it cannot push lower, the alignment or the maximum stiffness it
cannot push higher. The bench's value is measured by perturbation (procedures.cable.
perturbation) with a 95 % interval. The objective is met when the interval reaches within
`tolerance` of the achievable value: for isotropy (lower is better) when its low end is at most
achievable x (1 + tolerance), for alignment and maximum stiffness (higher is better) when its
high end is at least achievable x (1 - tolerance). As declared limits of the measured value
this is the tolerance band widened by the measurement's half interval on the side that counts,
which is what `limits` returns. The planned value is reported beside it, never judged.
"""

from __future__ import annotations

import math

LOWER_IS_BETTER = frozenset({"isotropy"})
"""Objectives whose measure improves downwards (the others: upwards)."""


def limits(objective: str, achievable: float, value: float, interval: tuple[float, float],
           tolerance: float) -> tuple[float | None, float | None]:
    """(low, high) limits of a measured objective value (module docstring)."""
    low, high = interval
    if not (math.isfinite(low) and math.isfinite(high)):
        return (None, None) if objective not in LOWER_IS_BETTER else (1.0, None)
    if objective in LOWER_IS_BETTER:
        return 1.0, achievable * (1.0 + tolerance) + (value - low)
    return achievable * (1.0 - tolerance) - (high - value), None
