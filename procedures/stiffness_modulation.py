"""stiffness-modulation: tension-only against base-reconfigured stiffness at one pose.

For each objective of the paper (isotropy lambda_max/lambda_min, eq. 8; alignment |v^T u| of
the major axis with `direction_deg`, eq. 9; maximum stiffness
lambda1^2 lambda2^2/(lambda1^2 + lambda2^2), eq. 10) the configuration optimiser (paper
eq. 7) plans the pose twice: tension-only (the base sliders l_i2 held at mid-travel) and with
base reconfiguration (all six). The sliders then go to each configuration through the drives
and the stiffness there is measured: with the sliders held, known forces (prompt
`apply_force:fx,fy`, as a weight hung over a pulley) of both signs along
`perturbation_directions` directions, each applied from the unloaded state and taken off
again, push the end-effector by at most `perturbation_mm`, and the tracker's settled positions
(loaded and unloaded) give K (procedures.cable.perturbation). Each force is sized from the
model so that, with the overshoot of a force step, no spring is predicted to leave the guard's
extension range; one that would have to stay below `min_perturbation_n` (the casters'
stiction) is left out and the configuration's check is partial.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from pydantic import Field

from models.cable_robot import CableRobotParams, pulling_map
from models.planning.config_optimiser import (
    ConfigurationResult,
    InfeasiblePoseError,
    Mode,
    optimise_configuration,
)
from models.planning.objectives import Direction, Isotropy, MaxStiffness, Objective
from procedures.base import Measurement, NodeRole, Procedure, ProcedureAbortError, RunContext
from procedures.cable import figures
from procedures.cable.parameters import CablePlanningParameters
from procedures.cable.perturbation import (
    StiffnessFit,
    fit_stiffness,
    force_magnitudes,
    perturbation_directions,
)
from procedures.cable.rig import CableRig, cable_nodes
from procedures.reporting import ReportSection, ReportTable

log = logging.getLogger(__name__)

MODES = (Mode.TENSION_ONLY, Mode.BASE_RECONFIGURATION)
PERTURBATION_RESERVE_M = 0.002
"""Room (m) a perturbation keeps inside the guard's extension range besides its predicted
peak, for the end-effector's friction offset and the model's error."""


def _key(objective: str, mode: Mode) -> str:
    """Measurement-name stem of an objective and mode, e.g. isotropy_base_reconfiguration."""
    return f"{objective}_{mode.value}".replace("-", "_")


class StiffnessModulationParameters(CablePlanningParameters):
    """Pose (mm), direction objective (deg) and the perturbation (mm, s)."""

    pose_mm: tuple[float, float] = (0.0, 0.0)
    direction_deg: float = 90.0
    """Desired direction of the stiffness ellipse's major axis (deg from x)."""
    perturbation_mm: float = Field(4.0, gt=0.0, le=20.0)
    """Largest end-effector displacement a perturbation force is sized for."""
    perturbation_directions: int = Field(4, ge=2, le=12)
    min_perturbation_n: float = Field(0.2, gt=0.0)
    """Forces the extension limits allow only below this are left out: they would not
    overcome the casters' stiction."""
    settle_s: float = Field(1.0, ge=0.0)
    average_s: float = Field(1.0, gt=0.0)

    @property
    def pose_m(self) -> NDArray[np.float64]:
        """`pose_mm` in m."""
        return np.asarray(self.pose_mm, dtype=float) * 1e-3

    @property
    def perturbation_m(self) -> float:
        """`perturbation_mm` in m."""
        return self.perturbation_mm * 1e-3


@dataclass(frozen=True)
class StiffnessCheck:
    """One objective and mode: planned configuration, predicted and measured stiffness.

    Sliders in mm (planner order l11, l21, l31, l12, l22, l32), poses in mm, stiffness in
    N/mm; objective_value is the paper's measure of the predicted K.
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
    perturbation_forces_n: list[float]
    """Magnitude of each perturbation force, in the order of the directions (N); 0 where
    the model left no room for one that overcomes stiction."""
    complete: bool
    """Every perturbation force could be applied."""
    measured_k_n_per_mm: list[list[float]] | None
    """None when the usable forces did not span two directions."""
    measured_eigenvalues_n_per_mm: list[float] | None
    measured_objective_value: float | None
    fit_residual_mm: float | None
    relative_error: float | None
    """|K_measured - K_predicted|_F / |K_predicted|_F."""


class StiffnessModulation(Procedure):
    """Plan per objective and mode, move there, measure K by perturbation forces."""

    parameters = StiffnessModulationParameters
    drive_feedback = frozenset()  # the sliders' positions only
    measurements = (
        Measurement("isotropy_tension_only", "", low=1.0,
                    description="lambda_max/lambda_min planned with the base fixed"),
        Measurement("isotropy_base_reconfiguration", "", low=1.0, high=1.01,
                    description="lambda_max/lambda_min planned with base reconfiguration"),
        Measurement("direction_tension_only", "", low=0.0, high=1.0,
                    description="|v^T u| of the major axis, base fixed"),
        Measurement("direction_base_reconfiguration", "", low=0.0, high=1.0,
                    description="|v^T u| of the major axis, base reconfigured"),
        Measurement("max_stiffness_tension_only", "(N/mm)^2", low=0.0,
                    description="lambda1^2 lambda2^2/(lambda1^2 + lambda2^2), base fixed"),
        Measurement("max_stiffness_base_reconfiguration", "(N/mm)^2", low=0.0,
                    description="lambda1^2 lambda2^2/(lambda1^2 + lambda2^2), base moved"),
        Measurement("stiffness_check_error_max", "", high=0.25,
                    description="worst |K_measured - K_predicted|_F / |K_predicted|_F over "
                                "the configurations perturbed in every direction"),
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

    def _objectives(self, p: StiffnessModulationParameters) -> dict[str, Objective]:
        angle = math.radians(p.direction_deg)
        return {"isotropy": Isotropy(),
                "direction": Direction(direction=(math.cos(angle), math.sin(angle))),
                "max-stiffness": MaxStiffness()}

    def run(self, ctx: RunContext) -> None:
        """Plan every objective and mode, then visit and measure each configuration."""
        p: StiffnessModulationParameters = ctx.params
        self.robot = p.robot()
        rig = CableRig(ctx, self.robot, p.rig_settings(), use_tracker=True,
                       extra_signals=("applied_force_x_n", "applied_force_y_n"))
        pose_m = p.pose_m
        for objective_name, objective in self._objectives(p).items():
            for mode in MODES:
                try:
                    plan = optimise_configuration(self.robot, pose_m, objective, mode=mode,
                                                  n_starts=p.n_starts,
                                                  limits=p.planning_limits())
                except InfeasiblePoseError as error:
                    raise ProcedureAbortError(str(error)) from None
                self.plans[_key(objective_name, mode)] = plan
                ctx.measure(_key(objective_name, mode),
                            plan.objective_value * (1e-6 if objective_name == "max-stiffness"
                                                    else 1.0))
        ctx.progress(0.05, "planned")
        rig.enable()
        for n, (key, plan) in enumerate(self.plans.items()):
            ctx.progress(0.05 + 0.95 * n / len(self.plans), f"{key}: move")
            rig.move_to(plan.sliders_m, p.move_speed_m_s)
            self.checks[key] = self._check(ctx, rig, p, key, plan)
            ctx.fit(key, self.checks[key])
        ctx.measure("stiffness_check_error_max",
                    max((c.relative_error for c in self.checks.values()
                         if c.complete and c.relative_error is not None), default=math.nan))
        ctx.progress(1.0, "done")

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

    def _check(self, ctx: RunContext, rig: CableRig, p: StiffnessModulationParameters,
               key: str, plan: ConfigurationResult) -> StiffnessCheck:
        """Perturb the held configuration from rest, force by force, and fit its stiffness."""
        rig.signals.update(applied_force_x_n=0.0, applied_force_y_n=0.0)
        rig.hold(p.settle_s)
        unloaded = rig.hold(p.average_s)
        units = perturbation_directions(p.perturbation_directions)
        low, high = rig.guard.extension_range_m
        magnitudes = force_magnitudes(
            units, plan.stiffness_n_per_m, pulling_map(self.robot, plan.l2_m, plan.pose_m),
            rig.monitor.extensions_m(unloaded.sliders_m, unloaded.pose_m),
            (low + PERTURBATION_RESERVE_M, high - PERTURBATION_RESERVE_M),
            p.perturbation_m)
        usable = magnitudes >= p.min_perturbation_n
        forces, poses = [np.zeros(2)], [unloaded.pose_m]
        for force in magnitudes[usable, None] * units[usable]:
            for applied in (force, np.zeros(2)):
                if applied.any():
                    self._apply(ctx, rig, applied)
                else:
                    self._remove(ctx, rig)
                rig.hold(p.settle_s)
                forces.append(applied)
                poses.append(rig.hold(p.average_s).pose_m)
        fit = fit_stiffness(forces, poses) if np.linalg.matrix_rank(units[usable]) == 2 else None
        if fit is not None:
            self.fits[key] = fit
        predicted = plan.stiffness_n_per_m
        return StiffnessCheck(
            objective=plan.objective.name, mode=plan.mode.value,
            sliders_mm=(plan.sliders_m * 1e3).tolist(), pose_mm=(plan.pose_m * 1e3).tolist(),
            predicted_k_n_per_mm=(predicted * 1e-3).tolist(),
            predicted_eigenvalues_n_per_mm=(plan.eigenvalues_n_per_m * 1e-3).tolist(),
            objective_value=plan.objective_value,
            measured_sliders_mm=(unloaded.sliders_m * 1e3).tolist(),
            measured_pose_mm=(unloaded.pose_m * 1e3).tolist(),
            perturbation_forces_n=np.where(usable, magnitudes, 0.0).tolist(),
            complete=bool(usable.all()),
            measured_k_n_per_mm=None if fit is None else (fit.stiffness_n_per_m * 1e-3).tolist(),
            measured_eigenvalues_n_per_mm=None if fit is None else (
                fit.eigenvalues_n_per_m * 1e-3).tolist(),
            measured_objective_value=None if fit is None else float(
                plan.objective.value(fit.stiffness_n_per_m)),
            fit_residual_mm=None if fit is None else fit.residual_rms_m * 1e3,
            relative_error=None if fit is None else float(
                np.linalg.norm(fit.stiffness_n_per_m - predicted) / np.linalg.norm(predicted)))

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
            rows.append((f"{plan.objective.name} / {plan.mode.value}",
                         *np.round(plan.sliders_m * 1e3, 1).tolist(),
                         *(plan.eigenvalues_n_per_m * 1e-3), plan.objective_value, *measured,
                         None if check is None else check.relative_error,
                         None if check is None else ("all" if check.complete else "partial")))
            views.append(figures.ConfigurationView(
                f"{plan.objective.name}, {plan.mode.value}", plan.l1_m, plan.l2_m,
                plan.pose_m, plan.stiffness_n_per_m,
                None if fit is None else fit.stiffness_n_per_m,
                None if fit is None else fit.unloaded_pose_m))
        table = ReportTable(("objective / mode", "l11 (mm)", "l21 (mm)", "l31 (mm)",
                             "l12 (mm)", "l22 (mm)", "l32 (mm)", "lambda1 (N/mm)",
                             "lambda2 (N/mm)", "objective (1 or (N/mm)^2)",
                             "measured lambda1 (N/mm)", "measured lambda2 (N/mm)",
                             "K error (relative)", "perturbations (directions)"),
                            tuple(rows), "planned slider positions and stiffness, and the "
                            "stiffness measured there")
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
