"""Report figures of the cable-robot procedures (matplotlib, no global state).

The robot is drawn to scale as in the paper's figures: the frame and its rails, the cable
anchors l_i1 (blue squares) and pulleys l_i2 (red circles) on their sides, the cables from the
pulleys to the end-effector, and the stiffness ellipse at the end-effector with semi-axes
proportional to the eigenvalues of K (the same scale in every figure), its major axis a green
arrow and its minor axis a yellow one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import NDArray

from models.cable_robot import CableRobotParams, pulley_positions, rail_directions, vertices
from procedures.reporting import new_figure

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

Array = NDArray[np.float64]

ELLIPSE_MM_PER_N_PER_MM = 1000.0
"""Semi-axis length (mm) of a stiffness ellipse per N/mm of eigenvalue, in every figure."""
SCALE_BAR_N_PER_MM = 0.1
"""The stiffness the scale bar of a configuration figure stands for (N/mm)."""


@dataclass(frozen=True)
class ConfigurationView:
    """One robot configuration to draw: sliders (m), pose (m), predicted and measured K (N/m)."""

    title: str
    l1_m: Array
    l2_m: Array
    pose_m: Array
    predicted_k_n_per_m: Array
    measured_k_n_per_m: Array | None = None
    measured_pose_m: Array | None = None


def _ellipse(ax: Axes, centre_mm: Array, k_n_per_m: Array, *, color: str, style: str,
             arrows: bool) -> None:
    """Stiffness ellipse of K at centre (mm), to scale; principal-axis arrows if asked."""
    from matplotlib.patches import Ellipse

    lam, vec = np.linalg.eigh(k_n_per_m)
    semi = lam * 1e-3 * ELLIPSE_MM_PER_N_PER_MM
    angle = float(np.degrees(np.arctan2(vec[1, 1], vec[0, 1])))
    ax.add_patch(Ellipse(tuple(centre_mm), 2 * semi[1], 2 * semi[0], angle=angle, fill=False,
                         edgecolor=color, linestyle=style, linewidth=1.5))
    if arrows:
        for axis, colour in ((1, "green"), (0, "gold")):
            dx, dy = vec[:, axis] * semi[axis]
            ax.arrow(centre_mm[0], centre_mm[1], dx, dy, color=colour, width=3.0,
                     length_includes_head=True, head_width=14.0)


def _scale_bar(ax: Axes, v_mm: Array) -> None:
    """A bar below the frame as long as the semi-axis of SCALE_BAR_N_PER_MM."""
    length = SCALE_BAR_N_PER_MM * ELLIPSE_MM_PER_N_PER_MM
    x0, y0 = v_mm[:, 0].min(), v_mm[:, 1].min() - 40.0
    ax.plot([x0, x0 + length], [y0, y0], color="red", linewidth=3.0, solid_capstyle="butt")
    ax.text(x0 + length + 10.0, y0, f"ellipse semi-axis {SCALE_BAR_N_PER_MM:g} N/mm",
            va="center", fontsize=7)


def configuration_legend(figure: Figure) -> None:
    """One legend for every configuration panel: markers, lines, ellipses and arrows."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import FancyArrow

    handles = [Line2D([], [], marker="s", color="tab:blue", linestyle="none"),
               Line2D([], [], marker="o", color="tab:red", linestyle="none"),
               Line2D([], [], color="black", linewidth=1.0),
               Line2D([], [], color="red", linewidth=1.5),
               Line2D([], [], color="darkred", linewidth=1.5, linestyle="--"),
               FancyArrow(0, 0, 1, 0, color="green", width=0.2),
               FancyArrow(0, 0, 1, 0, color="gold", width=0.2)]
    labels = ["cable anchor l_i1", "pulley l_i2", "cable to end-effector",
              "predicted stiffness ellipse", "measured stiffness ellipse",
              "major axis (stiffest direction)", "minor axis"]
    figure.legend(handles, labels, loc="lower center", ncol=4, fontsize=8, frameon=False)


def draw_configuration(ax: Axes, params: CableRobotParams, view: ConfigurationView) -> None:
    """Frame, sliders, cables and stiffness ellipses of one configuration on `ax` (mm)."""
    v = vertices(params) * 1e3
    t = rail_directions(params)
    closed = np.vstack([v, v[:1]])
    ax.plot(closed[:, 0], closed[:, 1], color="0.4", linewidth=1.0)
    anchors = v + view.l1_m[:, None] * 1e3 * t
    pulleys = pulley_positions(params, view.l2_m) * 1e3
    pose = view.pose_m * 1e3
    for i in range(3):
        ax.plot([anchors[i, 0], v[i, 0], pulleys[i, 0]], [anchors[i, 1], v[i, 1],
                                                         pulleys[i, 1]],
                color="0.75", linewidth=0.8)
        ax.plot([pulleys[i, 0], pose[0]], [pulleys[i, 1], pose[1]], color="black",
                linewidth=1.0)
    ax.plot(anchors[:, 0], anchors[:, 1], "s", color="tab:blue", markersize=6)
    ax.plot(pulleys[:, 0], pulleys[:, 1], "o", color="tab:red", markersize=6)
    ax.plot(*pose, "k.", markersize=6)
    _ellipse(ax, pose, view.predicted_k_n_per_m, color="red", style="-", arrows=True)
    if view.measured_k_n_per_m is not None:
        centre = pose if view.measured_pose_m is None else view.measured_pose_m * 1e3
        _ellipse(ax, centre, view.measured_k_n_per_m, color="darkred", style="--",
                 arrows=False)
    _scale_bar(ax, v)
    ax.set_aspect("equal")
    ax.set_title(view.title, fontsize=9)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")


def configurations(params: CableRobotParams, views: Sequence[ConfigurationView],
                   columns: int = 3) -> Figure:
    """A grid of configurations, `columns` per row."""
    rows = -(-len(views) // columns)
    figure = new_figure(figsize=(4.2 * columns, 4.2 * rows))
    for n, view in enumerate(views, start=1):
        draw_configuration(figure.add_subplot(rows, columns, n), params, view)
    figure.tight_layout(rect=(0.0, 0.08 / rows, 1.0, 1.0))
    configuration_legend(figure)
    return figure


class SliderPlan(Protocol):
    """What the trajectory plot reads of a planning.trajectory.SliderTrajectory."""

    @property
    def kind(self) -> str: ...

    @property
    def times_s(self) -> Array: ...

    @property
    def l1_m(self) -> Array: ...

    @property
    def l2_m(self) -> Array: ...


def slider_trajectories(plans: Sequence[SliderPlan]) -> Figure:
    """Slider positions (mm) against time of each plan, l1 and l2 of every side."""
    figure = new_figure(figsize=(11, 6))
    styles = {"raw": (":", 1.0), "velocity-limited": ("-", 1.6), "soft": ("--", 1.2)}
    colours = ("tab:blue", "tab:orange", "tab:green")
    for row, (label, attribute) in enumerate((("l_i1 (cable anchor)", "l1_m"),
                                              ("l_i2 (pulley)", "l2_m"))):
        ax = figure.add_subplot(2, 1, row + 1)
        for plan in plans:
            style, width = styles.get(plan.kind, ("-", 1.0))
            values = getattr(plan, attribute) * 1e3
            for i in range(3):
                ax.plot(plan.times_s, values[:, i], style, color=colours[i], linewidth=width,
                        label=f"{plan.kind} side {i + 1}")
        ax.set_ylabel(f"{label} (mm)")
        ax.grid(True, alpha=0.3)
    ax.set_xlabel("time (s)")
    figure.axes[0].legend(fontsize=7, ncol=3, loc="upper right")
    figure.tight_layout()
    return figure


@dataclass(frozen=True)
class TrackedRun:
    """One tracking run to plot: label, tracked and commanded positions (m, 2 columns)."""

    label: str
    tracked_m: Array
    commanded_m: Array


def tracked_circles(runs: Sequence[TrackedRun]) -> Figure:
    """Commanded against tracked paths (mm), and the tracking error along the path."""
    figure = new_figure(figsize=(11, 5))
    path_ax = figure.add_subplot(1, 2, 1)
    error_ax = figure.add_subplot(1, 2, 2)
    commanded = runs[0].commanded_m * 1e3
    path_ax.plot(commanded[:, 0], commanded[:, 1], "k-", linewidth=1.0, label="commanded")
    for run in runs:
        tracked = run.tracked_m * 1e3
        path_ax.plot(tracked[:, 0], tracked[:, 1], linewidth=1.2, label=f"{run.label} tracked")
        error = np.linalg.norm(run.tracked_m - run.commanded_m, axis=1) * 1e3
        fraction = np.linspace(0.0, 1.0, len(error))
        error_ax.plot(fraction, error, linewidth=1.0, label=run.label)
    path_ax.set_aspect("equal")
    path_ax.set_xlabel("x (mm)")
    path_ax.set_ylabel("y (mm)")
    path_ax.legend(fontsize=8)
    path_ax.grid(True, alpha=0.3)
    error_ax.set_xlabel("fraction of the path")
    error_ax.set_ylabel("|tracked - commanded| (mm)")
    error_ax.legend(fontsize=8)
    error_ax.grid(True, alpha=0.3)
    figure.tight_layout()
    return figure


class CalibrationPoint(Protocol):
    """What the calibration plot reads of a spring_calibration.CalibrationStep."""

    @property
    def cable(self) -> int: ...

    @property
    def direction(self) -> str: ...

    @property
    def length_mm(self) -> float: ...

    @property
    def force_n(self) -> float: ...


class LineOfSpring(Protocol):
    """What the calibration plot reads of a spring_fit.CableSpringFit."""

    @property
    def cable(self) -> int: ...

    @property
    def spring_rate_n_per_mm(self) -> float: ...

    @property
    def rest_length_mm(self) -> float: ...


def calibration_fits(points: Sequence[CalibrationPoint],
                     fits: Sequence[LineOfSpring]) -> Figure:
    """Force against cable length per cable, up and down passes, fitted line, residuals."""
    figure = new_figure(figsize=(4.0 * len(fits), 6))
    for n, fit in enumerate(fits):
        ax = figure.add_subplot(2, len(fits), n + 1)
        residual_ax = figure.add_subplot(2, len(fits), len(fits) + n + 1)
        mine = [p for p in points if p.cable == fit.cable]
        rho = np.array([p.length_mm for p in mine])
        line = np.linspace(fit.rest_length_mm, rho.max(), 2)
        ax.plot(line, fit.spring_rate_n_per_mm * (line - fit.rest_length_mm), "k-",
                linewidth=1.0, label=f"k = {fit.spring_rate_n_per_mm:.4f} N/mm")
        for direction, marker in (("up", "^"), ("down", "v")):
            chosen = [p for p in mine if p.direction == direction]
            lengths = np.array([p.length_mm for p in chosen])
            forces = np.array([p.force_n for p in chosen])
            ax.plot(lengths, forces, marker, linestyle="none", label=direction)
            residual_ax.plot(lengths, (forces - fit.spring_rate_n_per_mm
                                       * (lengths - fit.rest_length_mm)) * 1e3, marker,
                             linestyle="none")
        ax.set_title(f"cable {fit.cable}: l0 = {fit.rest_length_mm:.2f} mm", fontsize=9)
        ax.set_xlabel("cable length rho (mm)")
        ax.set_ylabel("force (N)")
        ax.legend(fontsize=7)
        ax.grid(True, alpha=0.3)
        residual_ax.axhline(0.0, color="k", linewidth=0.8)
        residual_ax.set_xlabel("cable length rho (mm)")
        residual_ax.set_ylabel("residual (mN)")
        residual_ax.grid(True, alpha=0.3)
    figure.tight_layout()
    return figure
