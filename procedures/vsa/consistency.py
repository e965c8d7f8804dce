"""Cross-checks of a VSA-HD run's own estimates: where two ways of measuring one quantity
disagree beyond their 95 % intervals and a tolerance, a figure that rests on either cannot be
trusted, and the run fails naming the disagreement (each check returns that sentence, or None).

- `fit_against_local`: each preset's zero-load stiffness, fitted spring model against the
  model-free local fit (procedures.vsa.stiffness), where the local fit determines it.
- `sweep_against_clamp`: the torque scale of the springs fitted to the loaded sweeps (known
  test load) against the one fitted to the clamp ramps (the clamp's torque sensor): a test load
  that is not the described one, or a torque sensor off its calibration, shows here.
- `gear_ratio_against_description`: motor 1's shaft angle per link angle in the no-load speed
  run (springs still) against stage x (N + 1) of the description.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from procedures.vsa.deformation import PresetResult
from procedures.vsa.spring_fit import SCALE, SpringModelFit


def _apart(a: float, a_ci: tuple[float, float], b: float, b_ci: tuple[float, float],
           tolerance: float) -> float | None:
    """a / b - 1 when a and b differ by more than `tolerance` (relative to b) beyond their
    intervals (low, high) combined in quadrature, else None."""
    half = math.hypot(0.5 * (a_ci[1] - a_ci[0]), 0.5 * (b_ci[1] - b_ci[0]))
    if abs(a - b) <= half + tolerance * abs(b):
        return None
    return a / b - 1.0


def fit_against_local(presets: Sequence[PresetResult], tolerance: float) -> str | None:
    """The presets whose fitted zero-load stiffness and local fit disagree, in one sentence."""
    problems = []
    for preset in presets:
        local = preset.local.stiffness_nm_per_rad
        if not math.isfinite(local):
            continue
        local_ci = preset.local.stiffness_ci95_nm_per_rad
        if not all(math.isfinite(v) for v in local_ci):
            continue
        apart = _apart(local, local_ci, preset.unloaded_nm_per_rad,
                       preset.unloaded_ci95_nm_per_rad, tolerance)
        if apart is not None:
            problems.append(f"at q2 = {preset.preset_rad:.4g} rad the model-free local fit "
                            f"gives {local:.4g} N m/rad and the fitted spring model "
                            f"{preset.unloaded_nm_per_rad:.4g} ({100 * apart:+.0f} %)")
    if not problems:
        return None
    return ("the zero-load stiffness estimates disagree: " + "; ".join(problems)
            + ": the sweeps do not follow the fitted model")


def sweep_against_clamp(sweeps: SpringModelFit, clamp: SpringModelFit, tolerance: float
                        ) -> str | None:
    """The sentence when the sweeps' and the clamp's spring torque scales disagree."""
    name = SCALE[sweeps.spring_kind]
    i = sweeps.names.index(name)
    j = clamp.names.index(name)
    apart = _apart(clamp.values[j], (clamp.ci95_low[j], clamp.ci95_high[j]), sweeps.values[i],
                   (sweeps.ci95_low[i], sweeps.ci95_high[i]), tolerance)
    if apart is None:
        return None
    return (f"sweep and clamp stiffness disagree by {100 * apart:+.0f} % ({name} "
            f"{sweeps.values[i]:.4g} from the loaded sweeps, {clamp.values[j]:.4g} from the "
            "clamp's torque sensor): the test load is not the described one, or the sensor "
            "is off its calibration")


def gear_ratio_against_description(measured: float, ci95: tuple[float, float],
                                   described: float, tolerance: float) -> str | None:
    """The sentence when the speed run's motor-to-link ratio is not the described one."""
    apart = _apart(measured, ci95, described, (described, described), tolerance)
    if apart is None:
        return None
    return (f"motor 1 turns {measured:.5g} times per link turn in the no-load speed run "
            f"where [dut] gives stage x (N + 1) = {described:.5g} ({100 * apart:+.1f} %): "
            "the gear ratios differ from the description")
