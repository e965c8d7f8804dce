"""The sweep report: report.html and report.pdf in the sweep's folder.

What it shows: the design and how many points ended how; for a sweep of seeds, the coverage
of every 95 % interval against the plant's truth (bench.sweep.coverage); the points that did
not pass, with their reasons; and per measurement a figure: against the first swept
parameter with the 95 % intervals as bars and the truth overlaid, or, when only seeds vary,
every seed's interval sorted by value (red where it misses the truth) beside the
distribution of the values.
"""

from __future__ import annotations

import html
import math
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from bench.formatting import DASH
from bench.run_folder import write_atomic
from bench.sweep.coverage import Coverage
from bench.sweep.table import SweepRow, measurement_units
from bench.tomlwrite import literal
from procedures.reporting import ReportTable

if TYPE_CHECKING:
    from matplotlib.figure import Figure

MAX_FIGURES = 24
"""Measurements drawn at most (the table has them all)."""


def coverage_table(found: Sequence[Coverage]) -> ReportTable:
    """Coverage per group and measurement, with the binomial interval and the verdict."""
    return ReportTable(
        ("measurement", "group", "unit", "seeds", "covered", "coverage (%)",
         "binomial 95 % (%)", "verdict"),
        tuple((c.name, c.group or DASH, c.unit or DASH, c.seeds, c.covered,
               f"{100 * c.rate:.1f}", f"{100 * c.low:.1f} .. {100 * c.high:.1f}", c.verdict)
              for c in found),
        "how often the 95 % interval held the plant's truth (Clopper-Pearson interval of "
        "the rate)")


def _points_table(rows: Sequence[SweepRow]) -> ReportTable:
    return ReportTable(("point", "seed", "parameters", "outcome", "run", "reason"), tuple(
        (r.point.key, r.point.seed,
         ", ".join(f"{k}={literal(v)}" for k, v in r.point.parameters.items()) or DASH,
         r.outcome, r.run_id or DASH, r.reason or DASH)
        for r in rows if r.outcome != "PASS"), "points that did not pass")


def _numeric_parameter(rows: Sequence[SweepRow], keys: Sequence[str]) -> str | None:
    for key in keys:
        values = [r.point.parameters.get(key) for r in rows]
        if all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
            return key
    return None


def _against_parameter(rows: Sequence[SweepRow], name: str, unit: str, key: str
                       ) -> Figure:
    from procedures.reporting import new_figure

    figure = new_figure(figsize=(7.5, 3.2))
    ax = figure.subplots()
    others = [k for k in rows[0].point.parameters if k != key]
    groups: dict[str, list[SweepRow]] = {}
    for row in rows:
        label = ", ".join(f"{k}={literal(row.point.parameters[k])}" for k in others)
        groups.setdefault(label, []).append(row)
    xs_all = sorted({float(r.point.parameters[key]) for r in rows})  # type: ignore[arg-type]
    spread = (xs_all[-1] - xs_all[0]) or 1.0
    for g, (label, members) in enumerate(groups.items()):
        seeds = sorted({r.point.seed for r in members})
        jitter = {s: 0.01 * spread * (i - (len(seeds) - 1) / 2) for i, s in enumerate(seeds)}
        x = [float(r.point.parameters[key]) + jitter[r.point.seed]  # type: ignore[arg-type]
             for r in members]
        y = [r.value(name) for r in members]
        below = [0.0 if (i := r.interval(name)) is None else r.value(name) - i[0]
                 for r in members]
        above = [0.0 if (i := r.interval(name)) is None else i[1] - r.value(name)
                 for r in members]
        ax.errorbar(x, y, yerr=[below, above], fmt="o", ms=3, capsize=2, lw=0.8,
                    color=f"C{g % 10}", label=label or "measured (95 % interval)")
        truth = sorted((float(r.point.parameters[key]), t)  # type: ignore[arg-type]
                       for r in members if (t := r.true_value(name)) is not None)
        if truth:
            ax.plot([t[0] for t in truth], [t[1] for t in truth], "x--", color="k", lw=0.8,
                    ms=5, label="plant truth" if g == 0 else None)
    ax.set_xlabel(key)
    ax.set_ylabel(f"{name} ({unit})" if unit else name)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="x-small", loc="best")
    return figure


def _over_seeds(rows: Sequence[SweepRow], name: str, unit: str) -> Figure:
    from procedures.reporting import new_figure

    figure = new_figure(figsize=(7.5, 3.0))
    left, right = figure.subplots(1, 2, gridspec_kw={"width_ratios": [3, 2]})
    taken = sorted((r for r in rows if math.isfinite(r.value(name))), key=lambda r: r.value(name))
    truths = [t for r in taken if (t := r.true_value(name)) is not None]
    for i, row in enumerate(taken):
        interval, truth = row.interval(name), row.true_value(name)
        missed = (interval is not None and truth is not None
                  and not interval[0] <= truth <= interval[1])
        colour = "#b00020" if missed else "#444444"
        if interval is not None:
            left.plot([i, i], interval, color=colour, lw=1.2)
        left.plot(i, row.value(name), "o", ms=2.5, color=colour)
    values = [r.value(name) for r in taken]
    right.hist(values, bins=max(5, min(20, len(values) // 3)), color="#888888")
    if truths:
        left.plot(range(len(taken)), [r.true_value(name) for r in taken], "_", color="C0",
                  ms=6, label="plant truth")
        right.axvline(sum(truths) / len(truths), color="C0", lw=1.2, label="plant truth")
        left.legend(fontsize="x-small", loc="best")
    label = f"{name} ({unit})" if unit else name
    left.set_xlabel("seeds, sorted by value")
    left.set_ylabel(label)
    right.set_xlabel(label)
    right.set_ylabel("seeds")
    for ax in (left, right):
        ax.grid(True, alpha=0.3)
    return figure


def figures(rows: Sequence[SweepRow], parameter_keys: Sequence[str]
            ) -> list[tuple[str, Figure]]:
    """One (caption, figure) per measurement with values (at most MAX_FIGURES)."""
    drawn = [r for r in rows if r.result.results is not None]
    if not drawn:
        return []
    key = _numeric_parameter(drawn, parameter_keys)
    found = []
    for name, unit in list(measurement_units(drawn).items())[:MAX_FIGURES]:
        if not any(math.isfinite(r.value(name)) for r in drawn):
            continue
        if key is not None:
            found.append((f"{name} against {key}: 95 % intervals as bars, the plant's truth "
                          "as crosses", _against_parameter(drawn, name, unit, key)))
        else:
            found.append((f"{name} over {len(drawn)} seeds: each seed's 95 % interval (red: "
                          "misses the truth) and the distribution of the values",
                          _over_seeds(drawn, name, unit)))
    return found


def render_page(*, sweep_id: str, procedure: str, summary: Sequence[tuple[str, object]],
                rows: Sequence[SweepRow], parameter_keys: Sequence[str],
                found: Sequence[Coverage]) -> str:
    """The report page (self-contained HTML)."""
    from bench.report import _STYLE, StoredFigure, _table, figure_svg
    from bench.report import _figure as figure_html

    outcomes = Counter(r.outcome for r in rows)
    meta = [*summary, ("outcomes", ", ".join(f"{n} {o}" for o, n in sorted(outcomes.items()))
                       or DASH)]
    head = "".join(f"<tr><th>{html.escape(k)}</th><td>{html.escape(str(v))}</td></tr>"
                   for k, v in meta)
    parts = [f"<h1>Sweep {html.escape(sweep_id)}: {html.escape(procedure)}</h1>"
             f'<table class="meta">{head}</table>']
    if found:
        parts.append(f"<h2>Coverage of the 95 % intervals</h2>{_table(coverage_table(found))}")
    failed = _points_table(rows)
    if failed.rows:
        parts.append(f"<h2>Points that did not pass</h2>{_table(failed)}")
    drawn = figures(rows, parameter_keys)
    if drawn:
        parts.append("<h2>Measurements</h2>")
        parts += [figure_html(StoredFigure(caption, figure_svg(figure)))
                  for caption, figure in drawn]
    return (f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>sweep "
            f"{html.escape(sweep_id)}</title><style>{_STYLE}</style></head><body>"
            f"{''.join(parts)}</body></html>\n")


def write_report(folder: Path, page: str) -> tuple[Path, Path]:
    """report.html and report.pdf in the sweep's folder."""
    from bench.report import write_pdf

    page_path, pdf_path = folder / "report.html", folder / "report.pdf"
    write_atomic(page_path, page)
    write_pdf(page, pdf_path)
    return page_path, pdf_path
