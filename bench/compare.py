"""`bench compare`: two runs side by side, measurement by measurement.

Each measurement of either run: both values with their 95 % intervals, the difference
(B - A) and whether it is significant at 95 %: the difference is larger than the half-width
of its own 95 % interval, sqrt(hA^2 + hB^2) (independent runs, normal errors). A measurement
without an interval in either run cannot be judged ("—"). The comparison report (HTML and
PDF) adds a chart of the differences with their intervals and the signals both runs
recorded, overlaid.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from bench.formatting import DASH, format_uncertainty, text_table
from bench.run_folder import write_atomic
from bench.run_record import MeasurementResult, RunRecord

MAX_OVERLAID_SIGNALS = 6


@dataclass(frozen=True)
class MeasurementComparison:
    """One measurement in both runs (None where a run lacks it)."""

    name: str
    unit: str
    a: MeasurementResult | None
    b: MeasurementResult | None

    @property
    def difference(self) -> float | None:
        """B - A (unit of the measurement)."""
        if self.a is None or self.b is None:
            return None
        return self.b.value - self.a.value

    @property
    def half_width95(self) -> float | None:
        """Half-width of the difference's 95 % interval, None when a run has none."""
        if self.a is None or self.b is None:
            return None
        ha, hb = self.a.half_width95, self.b.half_width95
        if ha is None or hb is None:
            return None
        return math.hypot(ha, hb)

    @property
    def significant(self) -> bool | None:
        """True when the difference exceeds its 95 % half-width; None when not judged."""
        difference, half = self.difference, self.half_width95
        if difference is None or half is None or not math.isfinite(difference):
            return None
        return abs(difference) > half


def compare(a: RunRecord, b: RunRecord) -> list[MeasurementComparison]:
    """Every measurement of `a` and `b`, in `a`'s order then `b`'s new ones."""
    names = list(a.measurements) + [n for n in b.measurements if n not in a.measurements]
    return [MeasurementComparison(n, (a.measurements.get(n) or b.measurements[n]).unit,
                                  a.measurements.get(n), b.measurements.get(n))
            for n in names]


def _verdict(significant: bool | None) -> str:
    return DASH if significant is None else ("yes" if significant else "no")


def comparison_rows(rows: Sequence[MeasurementComparison]) -> list[tuple[object, ...]]:
    """Table rows: name, unit, A, ±A, B, ±B, B - A, ± of the difference, significant."""
    def value(m: MeasurementResult | None) -> object:
        return None if m is None else m.value

    def band(m: MeasurementResult | None) -> str:
        return DASH if m is None else format_uncertainty(m.value, m.half_width95)

    return [(r.name, r.unit or DASH, value(r.a), band(r.a), value(r.b), band(r.b),
             r.difference, DASH if r.half_width95 is None else f"± {r.half_width95:.2g}",
             _verdict(r.significant)) for r in rows]


HEADER = ("measurement", "unit", "A", "A 95 %", "B", "B 95 %", "B - A", "diff. 95 %",
          "significant")


def comparison_text(a: RunRecord, b: RunRecord, rows: Sequence[MeasurementComparison]) -> str:
    """The table `bench compare` prints."""
    head = (f"A: {a.run_id} ({a.outcome}, DUT {a.metadata.dut or DASH})\n"
            f"B: {b.run_id} ({b.outcome}, DUT {b.metadata.dut or DASH})\n")
    return head + text_table(HEADER, comparison_rows(rows),
                             numeric=[False, False, True, False, True, False, True, False,
                                      False])


def _figures(a: RunRecord, b: RunRecord, rows: Sequence[MeasurementComparison],
             folders: tuple[Path, Path]) -> list[tuple[str, object]]:
    from procedures.reporting import new_figure

    figures: list[tuple[str, object]] = []
    judged = [(r, r.a.value, r.difference) for r in rows
              if r.a is not None and r.difference is not None and r.a.value != 0
              and math.isfinite(r.difference)]
    if judged:
        figure = new_figure(figsize=(8, 0.35 * len(judged) + 1.2))
        ax = figure.subplots()
        relative = [100 * d / abs(a) for _, a, d in judged]
        errors = [0.0 if r.half_width95 is None else 100 * r.half_width95 / abs(a)
                  for r, a, _ in judged]
        judged_rows = [r for r, _, _ in judged]
        colours = ["#b00020" if r.significant else "#444444" for r in judged_rows]
        ax.barh(range(len(judged)), relative, xerr=errors, color=colours, alpha=0.8,
                capsize=3)
        ax.set_yticks(range(len(judged)), [r.name for r in judged_rows], fontsize="small")
        ax.axvline(0.0, color="k", lw=0.8)
        ax.invert_yaxis()
        ax.set_xlabel("(B - A) / |A| (%), bars: 95 % interval of the difference")
        ax.grid(True, axis="x", alpha=0.3)
        figures.append(("measurements, B relative to A; red: significant at 95 %", figure))
    overlay = _overlay(folders, (a.run_id, b.run_id))
    if overlay is not None:
        figures.append(("signals both runs recorded, overlaid (A solid, B dashed)", overlay))
    return figures


def _overlay(folders: tuple[Path, Path], labels: tuple[str, str]) -> object | None:
    import pyarrow as pa

    from bench.signal_recorder import read_signals
    from procedures.reporting import new_figure

    try:
        tables = [read_signals(f) for f in folders]
    except (OSError, pa.ArrowInvalid):
        return None
    common = [f.name for f in tables[0].schema if f.name not in ("cycle", "time_s")
              and f.type == pa.float64() and f.name in tables[1].column_names]
    names = common[:MAX_OVERLAID_SIGNALS]
    if not names or not all(len(t) for t in tables):
        return None
    figure = new_figure(figsize=(8, 1.8 * len(names) + 0.6))
    axes = figure.subplots(len(names), 1, sharex=True, squeeze=False)[:, 0]
    for ax, name in zip(axes, names, strict=True):
        for table, style, label in zip(tables, ("-", "--"), labels, strict=True):
            ax.plot(table.column("time_s").to_numpy(), table.column(name).to_numpy(), style,
                    lw=1.0, label=label)
        ax.set_ylabel(name, fontsize="small")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize="small", loc="best")
    axes[-1].set_xlabel("bench time (s)")
    return figure


def write_comparison(path: Path, a: RunRecord, b: RunRecord,
                     rows: Sequence[MeasurementComparison], folders: tuple[Path, Path]
                     ) -> Path:
    """comparison HTML at `path` and its PDF beside it; returns the HTML path."""
    from bench.report import _STYLE as STYLE
    from bench.report import StoredFigure, StoredSection, _table, figure_svg, write_pdf
    from bench.report import _figure as figure_html
    from procedures.reporting import ReportTable

    table = ReportTable(HEADER, tuple(comparison_rows(rows)))
    stored = [StoredFigure(caption, figure_svg(figure))  # type: ignore[arg-type]
              for caption, figure in _figures(a, b, rows, folders)]
    section = StoredSection("Comparison", "", (table,), tuple(stored))
    runs = "".join(f"<tr><th>{k}</th><td>{r.run_id}</td><td>{r.procedure}</td>"
                   f"<td>{r.metadata.dut or DASH}</td><td>{r.outcome}</td>"
                   f"<td>{r.started_utc}</td></tr>" for k, r in (("A", a), ("B", b)))
    body = (f"<h1>Comparison: {b.procedure}</h1><table><tr><th>run</th><th>id</th>"
            f"<th>procedure</th><th>DUT</th><th>outcome</th><th>started (UTC)</th></tr>"
            f"{runs}</table><h2>Measurements</h2>{_table(table)}"
            + "".join(figure_html(f) for f in section.figures))
    page = (f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>compare "
            f"{a.run_id} {b.run_id}</title><style>{STYLE}</style></head><body>{body}"
            "</body></html>\n")
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, page)
    write_pdf(page, path.with_suffix(".pdf"))
    return path


def comparison_path(out_dir: Path, a: RunRecord, b: RunRecord) -> Path:
    """Where the comparison report of A and B goes: OUT/comparisons/A--B.html."""
    return out_dir / "comparisons" / f"{a.run_id}--{b.run_id}.html"

