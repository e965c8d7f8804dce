"""Report sections of the datasheet: the clamp ramp, the speed run and Table I side by side."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

from models import vsa
from models.vsa import DATASHEET_UNITS
from procedures.reporting import ReportSection, ReportTable, new_figure
from procedures.vsa.limits import ClampResult, SpeedResult
from procedures.vsa.report_deformation import fit_table
from procedures.vsa.table_i import PAPER_SYMBOLS, TABLE_I, TABLE_I_SOURCE

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def clamp_figure(clamp: ClampResult, nominal: vsa.VsaParams) -> Figure:
    """Sensor torque against motor 1 (after the stage) on both ramps, with the fitted spring
    model and the plateaus (dotted)."""
    figure = new_figure(figsize=(7.0, 4.0))
    axes = figure.add_subplot()
    ramp = clamp.data.ramps
    th1 = ramp[:, 1] - ramp[0, 1]
    model = -vsa.load_torque(clamp.fit.model(nominal), ramp[:, 1], ramp[:, 2],
                             clamp.fit.value("clamp_angle_rad"))
    axes.plot(1e3 * th1, ramp[:, 4], ".", ms=1.0, label="clamp torque sensor")
    axes.plot(1e3 * th1, model, "k.", ms=0.5, label="fitted spring model")
    for plateau in (clamp.data.positive, clamp.data.negative):
        axes.axhline(plateau.torque_nm, color="0.5", lw=0.6, ls=":")
    axes.set_xlabel("motor 1 angle th1 from the ramp's start (mrad)")
    axes.set_ylabel("output torque (N m)")
    axes.grid(True, alpha=0.3)
    axes.legend(fontsize=8)
    return figure


def speed_figure(speed: SpeedResult) -> Figure:
    """Link speed (finite differences) against link angle on the no-load run."""
    figure = new_figure(figsize=(7.0, 3.5))
    axes = figure.add_subplot()
    rate = np.gradient(speed.link_rad, speed.time_s)
    axes.plot(speed.link_rad, rate, lw=0.8, label="link speed")
    axes.axhline(speed.omega_rad_s, color="k", lw=0.8, ls="--",
                 label="omega (speed at zero gravity torque)")
    axes.set_xlabel("link angle (rad)")
    axes.set_ylabel("link speed (rad/s)")
    axes.grid(True, alpha=0.3)
    axes.legend(fontsize=8)
    return figure


def datasheet_table(measured: Mapping[str, float]) -> ReportTable:
    """The measured row next to the paper's Table I, with the deviation from the paper."""
    rows = []
    for name, unit in DATASHEET_UNITS.items():
        value, paper = measured.get(name), TABLE_I.get(name)
        deviation = None if value is None or paper is None else 100.0 * (value / paper - 1.0)
        rows.append((f"{name} ({PAPER_SYMBOLS[name]})", unit, value, paper, deviation))
    return ReportTable(("figure", "unit", "measured", "paper Table I", "vs paper (%)"),
                       tuple(rows), f"paper: {TABLE_I_SOURCE}")


def limit_sections(clamp: ClampResult, speed: SpeedResult, nominal: vsa.VsaParams
                   ) -> tuple[ReportSection, ...]:
    """Clamp ramp and speed run."""
    low, high = clamp.sigma_max_ci95_nm_per_rad
    omega_low, omega_high = speed.omega_ci95_rad_s
    gear_low, gear_high = speed.gear_ratio_ci95
    return (ReportSection("Maximum torque and stiffness (output clamped)", text=(
        f"Plateaus {clamp.data.positive.torque_nm:.4g} N m (limited by "
        f"{clamp.data.positive.limited_by}) and {clamp.data.negative.torque_nm:.4g} N m "
        f"(limited by {clamp.data.negative.limited_by}); link stiffness there "
        f"{clamp.sigma_positive_nm_per_rad:.4g} and {clamp.sigma_negative_nm_per_rad:.4g} "
        f"N m/rad; sigma_M, the larger, {clamp.sigma_max_nm_per_rad:.4g} N m/rad (95 %: "
        f"{low:.5g} .. {high:.5g}), from the spring model fitted to both ramps."),
        tables=(fit_table(clamp.fit, f"{clamp.fit.spring_kind} spring model fitted to both "
                                     "ramps (start: the torque-deformation fit)"),),
        figures=(("Output torque against motor 1 on both ramps",
                  clamp_figure(clamp, nominal)),)),
        ReportSection("No-load speed", text=(
            f"omega = {speed.omega_rad_s:.5g} rad/s (95 %: {omega_low:.5g} .. "
            f"{omega_high:.5g}), the link speed where the bar's gravity torque vanishes; motor "
            f"1 turns {speed.gear_ratio:.5g} times per link turn there (95 %: {gear_low:.5g} "
            f".. {gear_high:.5g})."),
            figures=(("Link speed on the no-load run", speed_figure(speed)),)))


def datasheet_section(measured: Mapping[str, float]) -> ReportSection:
    """The datasheet table against the paper."""
    return ReportSection("Datasheet against the paper (Table I)", tables=(
        datasheet_table(measured),))
