"""Report section of the stiffness-settling test: Fig. 14 and the per-run table."""

from __future__ import annotations

from typing import TYPE_CHECKING

from procedures.reporting import ReportSection, ReportTable, new_figure
from procedures.vsa.settling import SettlingResult

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def settling_figure(result: SettlingResult) -> Figure:
    """Fig. 14: q2 against time from the start of maximum activation, per start preset."""
    figure = new_figure(figsize=(7.0, 4.0))
    axes = figure.add_subplot()
    for run in result.runs:
        axes.plot(1e3 * run.time_s, run.th2_rad, lw=1.2,
                  label=f"from q2 = {run.start_rad:+.4g} rad")
        axes.axvline(1e3 * run.settling_time_s, color="0.5", lw=0.6, ls=":")
    axes.axhline(0.0, color="k", lw=0.6)
    axes.set_xlabel("time from maximum activation (ms)")
    axes.set_ylabel("preset q2 (rad)")
    axes.grid(True, alpha=0.3)
    axes.legend(fontsize=8)
    return figure


def settling_sections(result: SettlingResult) -> tuple[ReportSection, ...]:
    """Settling trajectories and the per-run table."""
    rows = tuple((f"{r.start_rad:+.4g} -> {r.target_rad:+.4g}", r.settling_time_s,
                  r.overshoot_rad, r.link_excursion_rad, r.return_time_s) for r in result.runs)
    table = ReportTable(("transfer (rad)", "settling time (s)", "overshoot (rad)",
                         "max |link| (rad)", "return time (s)"), rows,
                        f"settling band ±{result.band_rad:.3g} rad of q2 around the target")
    return (ReportSection("Stiffness settling trajectories", text=result.description,
                          tables=(table,), figures=(("q2 at maximum activation from symmetric "
                                                     "presets (paper Fig. 14)",
                                                     settling_figure(result)),)),)
