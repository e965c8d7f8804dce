"""stiffness-modulation: tension-only against base-reconfigured stiffness at one pose.

For each objective of the paper (isotropy lambda_max/lambda_min, eq. 8; alignment |v^T u| of
the major axis with `direction_deg`, eq. 9; maximum stiffness
lambda1^2 lambda2^2/(lambda1^2 + lambda2^2), eq. 10) the configuration optimiser (paper
eq. 7) plans the pose twice, before the bus (`prepare`: a pose no configuration holds is bad
input): tension-only (the base sliders l_i2 held at mid-travel) and with base reconfiguration
(all six). The planner's robot is the [dut] description, or the calibrated one
(`calibration_file`). The sliders then go to each configuration through the drives and the
stiffness there is measured: with the sliders held, known forces (prompt `apply_force:fx,fy`,
as a weight hung over a pulley), each applied from the unloaded state and taken off again,
push the end-effector by at most `perturbation_mm`, and the tracker's settled positions
(loaded and unloaded) give K with its 95 % interval (procedures.cable.perturbation). The
forces are chosen per configuration among 24 directions: the largest each allows with no
spring predicted to leave the guard's range even with the step's overshoot, those above the
casters' stiction (`min_perturbation_n`), up to `perturbation_directions` of them spread as
widely as they allow; K is identified when two are independent, and otherwise every figure of
that configuration is not measured, naming the spring whose range forbids the forces.

Verdicts come from the bench: each objective's measurement is its value of the measured K,
judged against what the planning model achieves there, with the measurement's uncertainty
(procedures.cable.verdict); the planned value is reported beside it. A major axis whose angle
the perturbations cannot pin down within `max_axis_uncertainty_deg` (a nearly round ellipse)
has no direction: the alignment is then not measured. `stiffness_check_error_max` compares the
measured K with the planner's prediction.
"""

from __future__ import annotations

import logging
import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pydantic import Field

from models.cable_robot import CableRobotParams, pulling_map, spring_extensions
from models.planning.config_optimiser import (
    ConfigurationResult,
    InfeasiblePoseError,
    PlanningMode,
    optimise_configuration,
)
from models.planning.objectives import Direction, Isotropy, MaxStiffness, Objective
from procedures.base import Measurement, NodeRole, Procedure, RunContext
from procedures.cable import figures
from procedures.cable.dut import described_robot
from procedures.cable.parameters import CablePlanningParameters
from procedures.cable.perturbation import (
    StiffnessFit,
    axis_spread_deg,
    candidate_directions,
    choose_directions,
    fit_stiffness,
    force_magnitudes,
    identifies,
    limiting_spring,
    major_axis_deg,
)
from procedures.cable.rig import CableRig, cable_nodes
from procedures.cable.verdict import limits
from procedures.reporting import ReportSection, ReportTable
from protocols.errors import BadInputError

log = logging.getLogger(__name__)

MODES = (PlanningMode.TENSION_ONLY, PlanningMode.BASE_RECONFIGURATION)
OBJECTIVES = ("isotropy", "direction", "max-stiffness")
CANDIDATE_DIRECTIONS = 24
"""Force directions considered at each configuration (15 deg apart)."""
PERTURBATION_RESERVE_M = 0.002
"""Room (m) a perturbation keeps inside the guard's extension range besides its predicted
peak, for the end-effector's friction offset and the model's error."""
MAX_STIFFNESS_SCALE = 1e-6
"""(N/m)^2 -> (N/mm)^2 of the maximum-stiffness measure."""


def _key(objective: str, mode: PlanningMode) -> str:
    """Measurement-name stem of an objective and mode, e.g. isotropy_base_reconfiguration."""
    return f"{objective}_{mode.value}".replace("-", "_")


class InfeasiblePlanningError(BadInputError):
    """No configuration holds the pose for an objective (found before the bus)."""


class StiffnessModulationParameters(CablePlanningParameters):
    """Pose (mm), direction objective (deg), the perturbation (mm, N, s) and the verdicts."""

    pose_mm: tuple[float, float] = (0.0, 0.0)
    direction_deg: float = 90.0
    """Desired direction of the stiffness ellipse's major axis (deg from x)."""
    perturbation_mm: float = Field(8.0, gt=0.0, le=20.0)
    """Largest end-effector displacement a perturbation force is sized for: the casters'
    stiction leaves the end-effector anywhere within about 1 mm of each equilibrium, so the
    wider the displacement, the finer the measured K."""
    perturbation_directions: int = Field(8, ge=2, le=CANDIDATE_DIRECTIONS)
    """Force directions used at each configuration (at most)."""
    min_perturbation_n: float = Field(0.2, gt=0.0)
    """Forces the extension limits allow only below this are left out: they would not
    overcome the casters' stiction."""
    settle_s: float = Field(1.0, ge=0.0)
    average_s: float = Field(1.0, gt=0.0)
    objective_tolerance: float = Field(0.01, ge=0.0, le=0.5)
    """How far (relative) the measured objective may fall short of what the planning model
    achieves, beyond the measurement's 95 % interval (procedures.cable.verdict)."""
    max_axis_uncertainty_deg: float = Field(30.0, gt=0.0, le=90.0)
    """Largest 95 % half interval of the measured major axis's angle for which it counts as
    a direction (the alignment is not measured beyond it)."""
    max_objective_uncertainty: float = Field(0.25, gt=0.0, le=1.0)
    """Largest 95 % half interval of a measured objective, relative to its value, for which
    it is judged (beyond it the perturbations did not measure it). The casters' stiction
    leaves each settled pose within about 1 mm of its equilibrium, so the default
    perturbations resolve K's eigenvalues to about +/-10 %, the isotropy (a ratio of two) to
    +/-12-15 % and the maximum stiffness (quadratic in them) to +/-16-21 %: a verdict is
    as fine as that interval, which is reported with it."""

    @property
    def pose_m(self) -> NDArray[np.float64]:
        """`pose_mm` in m."""
        return np.asarray(self.pose_mm, dtype=float) * 1e-3

    @property
    def perturbation_m(self) -> float:
        """`perturbation_mm` in m."""
        return self.perturbation_mm * 1e-3

    def objectives(self) -> dict[str, Objective]:
        """The paper's three objectives, the direction one towards `direction_deg`."""
        angle = math.radians(self.direction_deg)
        return {"isotropy": Isotropy(),
                "direction": Direction(direction=(math.cos(angle), math.sin(angle))),
                "max-stiffness": MaxStiffness()}


@dataclass(frozen=True)
class StiffnessCheck:
    """One objective and mode: planned configuration, predicted and measured stiffness.

    Sliders in mm (planner order l11, l21, l31, l12, l22, l32), poses in mm, stiffness in
    N/mm, forces in N, angles in deg; objective_value is the paper's measure of the
    predicted K (what the planning model achieves), measured_objective_value that of the
    measured K with its 95 % interval (None where K was not identified or, for the
    alignment, the major axis not; `not_measured` says why).
    """

    objective: str
    mode: str
    sliders_mm: list[float]
    pose_mm: list[float]
    predicted_k_n_per_mm: list[list[float]]
    predicted_eigenvalues_n_per_mm: list[float]
    objective_value: float
    measured_sliders_mm: list[float]
    measured_pose_mm: list[float]
    perturbation_forces_n: list[list[float]]
    """Every force applied (fx, fy), in order."""
    identified: bool
    """Two independent forces could be applied: K is measured."""
    not_measured: str
    measured_k_n_per_mm: list[list[float]] | None = None
    measured_k_ci95_n_per_mm: list[list[tuple[float, float]]] | None = None
    measured_eigenvalues_n_per_mm: list[float] | None = None
    measured_eigenvalues_ci95_n_per_mm: list[tuple[float, float]] | None = None
    measured_isotropy: float | None = None
    measured_isotropy_ci95: tuple[float, float] | None = None
    measured_major_axis_deg: float | None = None
    measured_major_axis_ci95_half_deg: float | None = None
    measured_objective_value: float | None = None
    measured_objective_ci95: tuple[float, float] | None = None
    fit_residual_mm: float | None = None
    relative_error: float | None = None
    """|K_measured - K_predicted|_F / |K_predicted|_F."""


def _entry(i: int, j: int, k: np.ndarray) -> np.ndarray:
    """K[..., i, j]."""
    return k[..., i, j]


def _eigenvalue(i: int, k: np.ndarray) -> np.ndarray:
    """The i-th (ascending) eigenvalue of K (..., 2, 2)."""
    return np.linalg.eigvalsh(k)[..., i]


def _measured(fit: StiffnessFit, objective: Objective, scale: float) -> dict[str, Any]:
    """The measured K's figures with their 95 % intervals (StiffnessCheck's fields)."""
    k_ci = [[fit.interval95(partial(_entry, i, j))[1:] for j in range(2)] for i in range(2)]
    eig_ci = [fit.interval95(partial(_eigenvalue, i))[1:] for i in (0, 1)]
    isotropy, *isotropy_ci = fit.interval95(Isotropy().value)
    value, *value_ci = fit.interval95(objective.value)
    return {
        "measured_k_n_per_mm": (fit.stiffness_n_per_m * 1e-3).tolist(),
        "measured_k_ci95_n_per_mm": [[(1e-3 * lo, 1e-3 * hi) for lo, hi in row]
                                     for row in k_ci],
        "measured_eigenvalues_n_per_mm": (fit.eigenvalues_n_per_m * 1e-3).tolist(),
        "measured_eigenvalues_ci95_n_per_mm": [(1e-3 * lo, 1e-3 * hi) for lo, hi in eig_ci],
        "measured_isotropy": isotropy, "measured_isotropy_ci95": tuple(isotropy_ci),
        "measured_major_axis_deg": float(major_axis_deg(fit.stiffness_n_per_m)),
        "measured_major_axis_ci95_half_deg": axis_spread_deg(fit.stiffness_draws()),
        "measured_objective_value": scale * value,
        "measured_objective_ci95": (scale * value_ci[0], scale * value_ci[1]),
        "fit_residual_mm": fit.residual_rms_m * 1e3}


def _unresolved(p: StiffnessModulationParameters, objective: str,
                measured: Mapping[str, Any]) -> str:
    """Why the measured objective cannot be judged (a sentence), or "" when it can: a major
    axis whose angle is not pinned down (a nearly round ellipse) has no direction; an
    interval wider than `max_objective_uncertainty` decides nothing."""
    spread = measured["measured_major_axis_ci95_half_deg"]
    if objective == "direction" and not spread <= p.max_axis_uncertainty_deg:
        low, high = measured["measured_isotropy_ci95"]
        return (f"the major axis is not identifiable: the measured ellipse is nearly round "
                f"(isotropy {measured['measured_isotropy']:.4g}, 95 %: {low:.4g} .. "
                f"{high:.4g}), its angle known only to +/-{spread:.0f} deg")
    value = measured["measured_objective_value"]
    low, high = measured["measured_objective_ci95"]
    half = 0.5 * (high - low) / abs(value) if value else math.inf
    if not half <= p.max_objective_uncertainty:
        return (f"the perturbations determine it only to +/-{100 * half:.0f} % (95 %), "
                f"beyond the {100 * p.max_objective_uncertainty:g} % it is judged by")
    return ""


class StiffnessModulation(Procedure):
    """Plan per objective and mode, move there, measure K by perturbation forces, judge the
    objectives by what was measured."""

    parameters = StiffnessModulationParameters
    drive_feedback = frozenset()  # the sliders' positions only
    measurements = (
        *(Measurement(_key(objective, mode), unit, low=low,
                      description=f"{what} of the measured K, {where} (limits: what the "
                                  "planning model achieves, within the tolerance and the "
                                  "measurement's 95 % interval)")
          for objective, unit, low, what in (
              ("isotropy", "", 1.0, "lambda_max/lambda_min"),
              ("direction", "", 0.0, "|v^T u| of the major axis"),
              ("max-stiffness", "(N/mm)^2", 0.0,
               "lambda1^2 lambda2^2/(lambda1^2 + lambda2^2)"))
          for mode, where in ((PlanningMode.TENSION_ONLY, "base fixed"),
                              (PlanningMode.BASE_RECONFIGURATION, "base reconfigured"))),
        Measurement("stiffness_check_error_max", "", high=0.25,
                    description="worst |K_measured - K_predicted|_F / |K_predicted|_F over "
                                "the configurations where K was identified"),
    )

    @classmethod
    def required_nodes(cls, params: object) -> Mapping[str, NodeRole]:
        """The sliders and the tracker."""
        return cable_nodes(force_sensor=False, tracker=True)

    def __init__(self) -> None:
        self.robot = CableRobotParams()
        self.plans: dict[str, ConfigurationResult] = {}
        self.checks: dict[str, StiffnessCheck] = {}
        self.fits: dict[str, StiffnessFit] = {}
        self._force_applied = False

    def prepare(self, params: StiffnessModulationParameters, dut: object) -> None:
        """Plan every objective and mode with the planner's robot; a pose that no
        configuration holds is bad input, before the bus."""
        described = described_robot(dut)
        self.robot = params.robot(described)
        pose = params.pose_m
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # the outcome is checked instead
            for name, objective in params.objectives().items():
                for mode in MODES:
                    try:
                        self.plans[_key(name, mode)] = optimise_configuration(
                            self.robot, pose, objective, mode=mode, n_starts=params.n_starts,
                            limits=params.planning_limits(described))
                    except InfeasiblePoseError as error:
                        raise InfeasiblePlanningError(
                            f"'procedure.pose_mm' = {params.pose_mm}: {error} (the {name} "
                            f"objective, {mode.value}, planned for {params.planned_for()})"
                        ) from None

    def run(self, ctx: RunContext) -> None:
        """Visit and measure each planned configuration, then judge the objectives."""
        p: StiffnessModulationParameters = ctx.params
        rig = CableRig(ctx, self.robot, p.rig_settings(described_robot(ctx.dut)), use_tracker=True,
                       extra_signals=("applied_force_x_n", "applied_force_y_n"))
        ctx.progress(0.05, "planned")
        rig.enable()
        objectives = p.objectives()
        for n, (key, plan) in enumerate(self.plans.items()):
            ctx.progress(0.05 + 0.95 * n / len(self.plans), f"{key}: move")
            rig.move_to(plan.sliders_m, p.move_speed_m_s)
            self.checks[key] = self._check(ctx, rig, p, key, plan,
                                           objectives[plan.objective.name])
            ctx.fit(key, self.checks[key])
            self._judge(ctx, p, key, self.checks[key])
        errors = [c.relative_error for c in self.checks.values() if c.relative_error is not None]
        if errors:
            ctx.measure("stiffness_check_error_max", max(errors))
        else:
            ctx.not_measured("stiffness_check_error_max",
                             "K was identified at no configuration")
        ctx.progress(1.0, "done")

    def _judge(self, ctx: RunContext, p: StiffnessModulationParameters, key: str,
               check: StiffnessCheck) -> None:
        """The objective's measurement from the measured K, or why it is not measured."""
        if check.measured_objective_value is None or check.measured_objective_ci95 is None:
            ctx.not_measured(key, check.not_measured)
            return
        scale = MAX_STIFFNESS_SCALE if check.objective == "max-stiffness" else 1.0
        ctx.measure(key, check.measured_objective_value, check.measured_objective_ci95,
                    limits=limits(check.objective, scale * check.objective_value,
                                  check.measured_objective_value, check.measured_objective_ci95,
                                  p.objective_tolerance))

    def _apply(self, ctx: RunContext, rig: CableRig, force_n: np.ndarray) -> None:
        ctx.prompt(f"apply_force:{force_n[0]:.6g},{force_n[1]:.6g}",
                   f"Hang ({force_n[0]:.3f}, {force_n[1]:.3f}) N on the end-effector.",
                   hold=rig.cycle)
        self._force_applied = True
        rig.signals.update(applied_force_x_n=float(force_n[0]),
                           applied_force_y_n=float(force_n[1]))

    def _remove(self, ctx: RunContext, rig: CableRig | None) -> None:
        ctx.prompt("remove_force", "Take the perturbation force off the end-effector.",
                   hold=None if rig is None else rig.cycle)
        self._force_applied = False
        if rig is not None:
            rig.signals.update(applied_force_x_n=0.0, applied_force_y_n=0.0)

    def _forces(self, p: StiffnessModulationParameters, rig: CableRig,
                plan: ConfigurationResult, extensions_m: np.ndarray) -> tuple[np.ndarray, str]:
        """The perturbation forces (m, 2) (N) for a configuration, or none and why."""
        units = candidate_directions(CANDIDATE_DIRECTIONS)
        low, high = rig.guard.extension_range_m
        allowed = (low + PERTURBATION_RESERVE_M, high - PERTURBATION_RESERVE_M)
        pulling = pulling_map(self.robot, plan.l2_m, plan.pose_m)
        magnitudes = force_magnitudes(units, plan.stiffness_n_per_m, pulling, extensions_m,
                                      allowed, p.perturbation_m)
        chosen = choose_directions(units, magnitudes, p.min_perturbation_n,
                                   p.perturbation_directions)
        if identifies(units[chosen]):
            return magnitudes[chosen, None] * units[chosen], ""
        spring, extension = limiting_spring(units, plan.stiffness_n_per_m, pulling,
                                            extensions_m, allowed, p.min_perturbation_n)
        planned = spring_extensions(self.robot, plan.l1_m, plan.l2_m, plan.pose_m)[spring - 1]
        return np.zeros((0, 2)), (
            f"no two independent forces of at least {p.min_perturbation_n:g} N keep every "
            f"spring inside its range: spring {spring} at {extension * 1e3:.1f} mm extension "
            f"(planned {planned * 1e3:.1f} mm; range {allowed[0] * 1e3:.1f} .. "
            f"{allowed[1] * 1e3:.1f} mm, the force's step or its release swing included) "
            f"forbids them")

    def _check(self, ctx: RunContext, rig: CableRig, p: StiffnessModulationParameters,
               key: str, plan: ConfigurationResult, objective: Objective) -> StiffnessCheck:
        """Perturb the held configuration from rest, force by force, and fit its stiffness."""
        rig.signals.update(applied_force_x_n=0.0, applied_force_y_n=0.0)
        rig.hold(p.settle_s)
        unloaded = rig.hold(p.average_s)
        perturbations, reason = self._forces(
            p, rig, plan, rig.monitor.extensions_m(unloaded.sliders_m, unloaded.pose_m))
        forces, poses = [np.zeros(2)], [unloaded.pose_m]
        for force in perturbations:
            for applied in (force, np.zeros(2)):
                if applied.any():
                    self._apply(ctx, rig, applied)
                else:
                    self._remove(ctx, rig)
                rig.hold(p.settle_s)
                forces.append(applied)
                poses.append(rig.hold(p.average_s).pose_m)
        scale = MAX_STIFFNESS_SCALE if plan.objective.name == "max-stiffness" else 1.0
        common: dict[str, Any] = dict(
            objective=plan.objective.name, mode=plan.mode.value,
            sliders_mm=(plan.sliders_m * 1e3).tolist(), pose_mm=(plan.pose_m * 1e3).tolist(),
            predicted_k_n_per_mm=(plan.stiffness_n_per_m * 1e-3).tolist(),
            predicted_eigenvalues_n_per_mm=(plan.eigenvalues_n_per_m * 1e-3).tolist(),
            objective_value=plan.objective_value,
            measured_sliders_mm=(unloaded.sliders_m * 1e3).tolist(),
            measured_pose_mm=(unloaded.pose_m * 1e3).tolist(),
            perturbation_forces_n=perturbations.tolist())
        if reason:
            return StiffnessCheck(identified=False, not_measured=reason, **common)
        fit = fit_stiffness(forces, poses)
        self.fits[key] = fit
        measured = _measured(fit, objective, scale)
        predicted = plan.stiffness_n_per_m
        measured["relative_error"] = float(np.linalg.norm(fit.stiffness_n_per_m - predicted)
                                           / np.linalg.norm(predicted))
        reason = _unresolved(p, plan.objective.name, measured)
        if reason:
            measured.update(measured_objective_value=None, measured_objective_ci95=None)
        return StiffnessCheck(identified=True, not_measured=reason, **common, **measured)

    def teardown(self, ctx: RunContext) -> None:
        """Take a perturbation force off first, then leave every drive safe."""
        if self._force_applied:
            try:
                self._remove(ctx, None)
            except Exception as error:  # the drives are made safe whatever happened here
                log.warning("could not take the perturbation force off: %s", error)
        super().teardown(ctx)

    def report_sections(self) -> tuple[ReportSection, ...]:
        """Configurations to scale with predicted and measured ellipses, and the table."""
        if not self.plans:
            return ()
        rows = []
        views = []
        for key, plan in self.plans.items():
            check = self.checks.get(key)
            fit = self.fits.get(key)
            measured = (None, None) if fit is None else tuple(fit.eigenvalues_n_per_m * 1e-3)
            value = None if check is None else check.measured_objective_value
            interval = None if check is None else check.measured_objective_ci95
            scale = MAX_STIFFNESS_SCALE if plan.objective.name == "max-stiffness" else 1.0
            rows.append((f"{plan.objective.name} / {plan.mode.value}",
                         *np.round(plan.sliders_m * 1e3, 1).tolist(),
                         *(plan.eigenvalues_n_per_m * 1e-3), scale * plan.objective_value,
                         *measured, value,
                         "–" if interval is None else f"{interval[0]:.4g} .. {interval[1]:.4g}",
                         None if check is None else check.relative_error,
                         None if check is None else (check.not_measured or "measured")))
            views.append(figures.ConfigurationView(
                f"{plan.objective.name}, {plan.mode.value}", plan.l1_m, plan.l2_m,
                plan.pose_m, plan.stiffness_n_per_m,
                None if fit is None else fit.stiffness_n_per_m,
                None if fit is None else fit.unloaded_pose_m))
        table = ReportTable(("objective / mode", "l11 (mm)", "l21 (mm)", "l31 (mm)",
                             "l12 (mm)", "l22 (mm)", "l32 (mm)", "lambda1 (N/mm)",
                             "lambda2 (N/mm)", "planned (1 or (N/mm)^2)",
                             "measured lambda1 (N/mm)", "measured lambda2 (N/mm)",
                             "measured (1 or (N/mm)^2)", "measured 95 % interval",
                             "K error (relative)", "measurement"),
                            tuple(rows), "planned slider positions and stiffness (planned: "
                            "what the planning model achieves), and the stiffness measured "
                            "there (measured: the bench's, judged)")
        caption = (f"planned configurations to scale: cable anchors (blue squares), pulleys "
                   f"(red circles), predicted stiffness ellipse (red, "
                   f"{figures.ELLIPSE_MM_PER_N_PER_MM:g} mm per N/mm) with its major (green) "
                   f"and minor (yellow) axes, measured ellipse dashed")
        return (ReportSection("Stiffness modulation", "tension-only (top) against base "
                              "reconfiguration (bottom) for each objective", (table,),
                              ((caption, figures.configurations(
                                  self.robot, self._by_mode(views))),)),)

    @staticmethod
    def _by_mode(views: list[figures.ConfigurationView]) -> list[figures.ConfigurationView]:
        """Tension-only views first, then base reconfiguration (plans alternate by mode)."""
        return views[0::2] + views[1::2]
