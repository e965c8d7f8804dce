"""Report sections of the torque-deformation test: Fig. 12 and 13, fit and stiffness tables."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from models import vsa
from procedures.reporting import ReportSection, ReportTable, new_figure
from procedures.vsa.deformation import DeformationResult
from procedures.vsa.spring_fit import SpringModelFit

_PLOT_STRIDE = 10  # every 10th filtered sample (100 Hz at 1 kHz) is plotted

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def _preset_colours(presets: Sequence[float], top: float) -> list[tuple[float, ...]]:
    from matplotlib import colormaps

    # by rank, not by value: neighbouring presets get colours that can be told apart
    ranks = {p: k for k, p in enumerate(sorted(set(presets)))}
    if len(ranks) <= 10:
        return [colormaps["tab10"](ranks[p]) for p in presets]
    return [colormaps["turbo"](0.05 + 0.9 * ranks[p] / (len(ranks) - 1)) for p in presets]


def torque_deflection_figure(result: DeformationResult) -> Figure:
    """Fig. 12: spring torque (the known load's less the fitted link damping's) against
    deflection, one colour per preset."""
    figure = new_figure(figsize=(7.0, 4.5))
    axes = figure.add_subplot()
    damping = result.fit.value("link_damping_nm_s_per_rad")
    presets = [p.preset_rad for p in result.presets]
    for preset, colour in zip(result.presets, _preset_colours(presets, result.preset_max_rad),
                              strict=True):
        for n, sweep in enumerate(preset.sweeps):
            spring = sweep.known_torque_nm - damping * sweep.link_rate_rad_s
            axes.plot(1e3 * sweep.deflection_rad[::_PLOT_STRIDE], spring[::_PLOT_STRIDE],
                      color=colour, lw=0.8,
                      label=f"q2 = {preset.preset_rad:.4g} rad" if n == 0 else None)
    axes.set_xlabel("deflection q - q0(q1, q2) (mrad)")
    axes.set_ylabel("spring torque on the link (N m)")
    axes.grid(True, alpha=0.3)
    axes.legend(fontsize=8)
    return figure


def stiffness_range_figure(result: DeformationResult, nominal: vsa.VsaParams) -> Figure:
    """Fig. 13: stiffness against load torque per preset, from the fitted model (lines) and
    from model-free local fits (dots), with the nominal model's range up to its maximum
    torque (dashed)."""
    figure = new_figure(figsize=(7.0, 4.5))
    axes = figure.add_subplot()
    presets = [p.preset_rad for p in result.presets]
    for preset, colour in zip(result.presets, _preset_colours(presets, result.preset_max_rad),
                              strict=True):
        axes.plot(preset.curve_torque_nm, preset.curve_fitted_nm_per_rad, color=colour,
                  lw=1.5, label=f"q2 = {preset.preset_rad:.4g} rad")
        axes.plot(preset.curve_torque_nm, preset.curve_local_nm_per_rad, ".", color=colour,
                  ms=3)
    top = vsa.max_link_torque(nominal, result.preset_max_rad)
    torque = np.linspace(-top, top, 101)
    for n, preset_rad in enumerate((0.0, result.preset_max_rad)):
        axes.plot(torque, vsa.stiffness_at(nominal, preset_rad, torque), "k--", lw=1.0,
                  label="nominal model range" if n == 0 else None)
    axes.set_yscale("log")
    axes.set_xlabel("load torque on the link (N m)")
    axes.set_ylabel("link stiffness (N m/rad)")
    axes.grid(True, which="both", alpha=0.3)
    axes.legend(fontsize=7)
    return figure


def fit_table(fit: SpringModelFit, caption: str) -> ReportTable:
    """Fitted parameters with their 95 % half intervals (absolute and relative), the start."""
    rows = tuple((name, value, 0.5 * (high - low) if high > low else "fixed",
                  f"{50.0 * (high - low) / abs(value):.2g} %" if value and high > low else "–",
                  start)
                 for name, value, low, high, start in zip(fit.names, fit.values, fit.ci95_low,
                                                          fit.ci95_high, fit.start,
                                                          strict=True))
    return ReportTable(("parameter", "fitted", "± 95 %", "± 95 % (rel.)", "start"), rows,
                       f"{caption}: {fit.samples} samples, residual RMS "
                       f"{fit.residual_rms_nm:.3g} N m, {fit.nfev} evaluations")


def unloaded_table(result: DeformationResult, nominal: vsa.VsaParams) -> ReportTable:
    """Zero-load stiffness per preset: fitted model with its interval, local fit, nominal."""
    rows = tuple((f"{p.preset_rad:.4g}", p.unloaded_nm_per_rad,
                  f"{p.unloaded_ci95_nm_per_rad[0]:.5g} .. {p.unloaded_ci95_nm_per_rad[1]:.5g}",
                  p.local.stiffness_nm_per_rad, p.local.samples,
                  float(vsa.stiffness_at(nominal, p.preset_rad))) for p in result.presets)
    return ReportTable(("preset q2 (rad)", "fitted model (N m/rad)", "95 % interval", "local fit",
                        "local samples", "nominal model"), rows,
                       "stiffness at zero load: the fitted spring model's, and a model-free "
                       f"local fit within ±{result.presets[0].local.window_nm:g} N m")


def deformation_sections(result: DeformationResult) -> tuple[ReportSection, ...]:
    """Torque-deflection family, stiffness range vs load, the fits."""
    nominal = result.nominal
    rep = result.repeatability
    return (
        ReportSection("Torque-deflection family", figures=(
            ("Torque against deflection per stiffness preset (paper Fig. 12); the known load's "
             "torque less the fitted link damping's",
             torque_deflection_figure(result)),)),
        ReportSection("Stiffness range vs load", tables=(unloaded_table(result, nominal),),
                      figures=(("Stiffness against load torque per preset: fitted model "
                                "(lines), local fits (dots), nominal range (dashed) (paper "
                                "Fig. 13)",
                                stiffness_range_figure(result, nominal)),)),
        ReportSection("Spring-model fit", text=(
            f"Preset repeatability over {rep.samples} samples: max "
            f"{100 * rep.max_relative_error:.3g} %, mean {100 * rep.mean_relative_error:.3g} % "
            "of the rated preset."),
            tables=(fit_table(result.fit, f"{result.fit.spring_kind} spring model fitted to "
                                          "the sweeps"),)),
    )
