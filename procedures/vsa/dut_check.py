"""Is the actuator on the bench the one its [dut] description gives? Checks from what the bus
measures, before the description is relied on and beside the figures it gives.

Gravity moment (`gravity_moment`, at the first sweep, preset 0, where no preload is at stake).
With ideal harmonic drives the link's balance through motor 1 is exact whatever the springs:
the motor shaft carries J_r s1'' + friction + (J_L q'' + c q' + M g r sin q) / G, where
G = stage x (N + 1) is the motor-to-link ratio, M g r the test load's gravity moment and J_L
the link inertia. A linear fit of motor 1's torque on those regressors (all filtered by the
analysis filter, procedures.vsa.dynamics) gives M g r / G; with the described G it is the
gravity moment the bench shows, and it must be the described one within `dut_tolerance`: a
different test mass or arm, or a different gear ratio, shows here (the two cannot be told
apart from this alone, and either makes every stiffness figure wrong).

Springs (`SpringMonitor`, every cycle of a preset move): motor 2 holds the preload
tau_s2(f2) / G with f2 from the measured angles. Where its torque, less the planned rotor
inertia, differs from what the described springs need by more than a band (friction, the
loop) plus a fraction of it (springs that differ but still behave), the move stops, the
actuator goes back along its own path, and the run fails naming the difference: a spring of
another family or geometry would otherwise be driven towards its rating.

Each finding is a `DutMismatchError` with one sentence; the procedures turn it into a FAIL
(procedures.vsa.mismatch) after the actuator is safe.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from models import vsa
from models.fits import fit_linear
from procedures.base import ProcedureAbortError
from procedures.vsa.dynamics import GaussianFilter

FRICTION_SPEED_RAD_S = 1.0
"""Speed (rad/s at the shaft) over which the Coulomb regressor tanh(w / w_s) turns over."""


class DutMismatchError(ProcedureAbortError):
    """The actuator on the bench differs from its [dut] description (one sentence)."""


@dataclass(frozen=True)
class GravityMoment:
    """The gravity moment motor 1 holds (N m, through the described gear ratio) with its 95 %
    interval (low, high), the described one, the relative difference, and the fit's other
    figures: link inertia (kg m^2, described ratio), rotor inertia (kg m^2), Coulomb friction
    (N m at the shaft), residual RMS (N m), samples and the correlation inflation."""

    measured_nm: float
    ci95_nm: tuple[float, float]
    described_nm: float
    relative_difference: float
    link_inertia_kg_m2: float
    rotor_inertia_kg_m2: float
    coulomb_friction_nm: float
    residual_rms_nm: float
    samples: int
    inflation: float

    def mismatch(self, tolerance: float, gear_ratio: float) -> str | None:
        """The sentence naming the difference when it is beyond `tolerance` (relative) and
        beyond the interval, else None; `gear_ratio` is the described G."""
        low, high = self.ci95_nm
        inside = low <= self.described_nm * (1.0 + tolerance) and \
            high >= self.described_nm * (1.0 - tolerance)
        if inside:
            return None
        return (f"motor 1 holds a gravity moment of {self.measured_nm:.4g} N m where the "
                f"described test load gives {self.described_nm:.4g} N m "
                f"({100 * self.relative_difference:+.1f} %, through the described gear ratio "
                f"{gear_ratio:.5g}): the test load or the gear ratios differ from [dut]")


def gravity_moment(trace: np.ndarray, model: vsa.VsaParams, load: vsa.LinkLoad,
                   filt: GaussianFilter) -> GravityMoment:
    """The gravity-moment fit (module docstring) of a sweep's trace (columns of
    procedures.vsa.actuator.TRACE_COLUMNS) with the test mass hung; `model` and `load` are
    the described actuator and test load."""
    th1, link, torque = trace[:, 1], trace[:, 3], trace[:, 5]
    shaft = model.stage_ratio * th1
    speed = np.gradient(shaft, filt.dt_s)
    design = np.column_stack([
        filt.acceleration(shaft), filt.acceleration(link), filt.rate(shaft),
        filt.smooth(np.tanh(speed / FRICTION_SPEED_RAD_S)), filt.smooth(np.sin(link)),
        np.ones(len(filt.trim(link)))])
    fit = fit_linear(design, filt.smooth(torque))
    gear = model.motor_to_link_ratio
    low, high = fit.interval95(4)
    measured, described = gear * float(fit.coefficients[4]), load.gravity_moment_nm()
    return GravityMoment(measured, (gear * low, gear * high), described,
                         measured / described - 1.0, gear * float(fit.coefficients[1]),
                         float(fit.coefficients[0]), float(fit.coefficients[3]),
                         fit.residual_rms, len(design), fit.inflation)


@dataclass(frozen=True)
class SpringMonitor:
    """Motor 2's torque against the described springs (module docstring): `band_nm` (N m at
    the shaft) plus `fraction` of what the springs need."""

    model: vsa.VsaParams
    kind: str
    """The described spring family (for the message)."""
    band_nm: float
    fraction: float

    def needed_nm(self, th1_rad: float, th2_rad: float, link_rad: float) -> float:
        """Motor 2's holding torque (N m at the shaft) the described springs need at the
        measured angles (rad)."""
        _, f2 = vsa.node_angles(self.model, th1_rad, th2_rad, link_rad)
        return float(self.model.spring2.torque(f2)) / self.model.motor_to_link_ratio

    def excess_nm(self, torque_nm: float, inertial_nm: float, needed_nm: float) -> float:
        """How far (N m) motor 2's torque less its planned inertial part lies beyond the
        band around what the springs need; > 0 counts as a mismatch."""
        return abs(torque_nm - inertial_nm - needed_nm) - (self.band_nm
                                                            + self.fraction * abs(needed_nm))


def spring_mismatch(what: str, th2_rad: float, torque_nm: float, needed_nm: float,
                    kind: str) -> DutMismatchError:
    """The error naming motor 2's torque against the described springs'."""
    return DutMismatchError(
        f"{what}, motor 2 needed {1e3 * torque_nm:.3g} mN m at q2 = {th2_rad:.4g} rad where "
        f"the described {kind} springs need {1e3 * needed_nm:.3g} mN m: the springs differ "
        "from [dut] (the actuator stopped and went back)")


def link_excursion_mismatch(what: str, link_rad: float, limit_rad: float) -> DutMismatchError:
    """The error naming a link that leaves where the described model holds it."""
    return DutMismatchError(
        f"{what}, the link moved to {link_rad:+.3g} rad where the described actuator holds it "
        f"within {limit_rad:g} rad: the actuator differs from [dut] (it stopped and went back)")
