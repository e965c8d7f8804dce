"""The characterisation report: one self-contained HTML page per run.

Built from the run record (outcome, measurements with units and limits, fits, cycle and bus
statistics, the simulated plant's truth) plus the sections a procedure adds (figures, tables,
text). Figures are matplotlib figures embedded as PNG data URIs, so the page opens in any
browser without the run folder beside it.
"""

from __future__ import annotations

import base64
import html
import io
import logging
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

from matplotlib.figure import Figure

from bench.run_record import RunRecord, jsonable
from procedures.base import Procedure
from procedures.reporting import ReportSection, ReportTable

log = logging.getLogger(__name__)

_STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 70em; color: #222; }
h1 { margin-bottom: 0.2em; } h2 { border-bottom: 1px solid #ccc; padding-bottom: 0.2em; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: right; }
th { background: #f3f3f3; } td.name, th.name { text-align: left; }
.PASS { color: #176b1f; font-weight: bold; } .FAIL { color: #b00020; font-weight: bold; }
.ABORTED { color: #a65b00; font-weight: bold; }
figure { margin: 1em 0; } figcaption { color: #555; font-size: 0.9em; }
img { max-width: 100%; }
"""


def format_number(value: object) -> str:
    """A number with four significant digits; other values as text; None as a dash."""
    if value is None:
        return "–"
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, int | float):
        if not math.isfinite(value):
            return "–"
        return f"{value:.4g}"
    return str(value)


def figure_data_uri(figure: Figure) -> str:
    """The figure as a PNG data URI (100 dpi)."""
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=100, bbox_inches="tight")
    return "data:image/png;base64," + base64.b64encode(buffer.getvalue()).decode("ascii")


def _table(table: ReportTable) -> str:
    header = "".join(f'<th class="{"name" if i == 0 else ""}">{html.escape(h)}</th>'
                     for i, h in enumerate(table.header))
    body = "".join(
        "<tr>" + "".join(
            f'<td class="{"name" if i == 0 else ""}">{html.escape(format_number(cell))}</td>'
            for i, cell in enumerate(row)) + "</tr>"
        for row in table.rows)
    caption = f"<caption>{html.escape(table.caption)}</caption>" if table.caption else ""
    return f"<table>{caption}<tr>{header}</tr>{body}</table>"


def _truth_value(truth: object, name: str) -> float | None:
    if isinstance(truth, Mapping):
        value = truth.get(name)
        if isinstance(value, int | float) and not isinstance(value, bool):
            return float(value)
    return None


def measurement_table(record: RunRecord) -> ReportTable:
    """Measurements with limits and verdicts, and the plant's truth beside them when simulated."""
    rows: list[tuple[object, ...]] = []
    for name, m in record.measurements.items():
        truth = _truth_value(record.sim_truth, name) if record.simulated else None
        error = (100.0 * (m.value - truth) / truth) if truth not in (None, 0.0) else None
        rows.append((name, m.value, m.unit, m.low, m.high,
                     "PASS" if m.passed else "FAIL", truth, error))
    for name, missing in record.not_measured.items():
        truth = _truth_value(record.sim_truth, name) if record.simulated else None
        rows.append((name, None, missing.unit, missing.low, missing.high,
                     f"not measured: {missing.reason}", truth, None))
    return ReportTable(("measurement", "value", "unit", "low", "high", "verdict",
                        "plant truth", "error %"), tuple(rows))


def _mapping_table(title: str, mapping: Mapping[str, object]) -> ReportTable:
    return ReportTable(("quantity", title), tuple((k, v) for k, v in mapping.items()
                                                   if not isinstance(v, Mapping | list)))


def _section(section: ReportSection) -> str:
    parts = [f"<h2>{html.escape(section.title)}</h2>"]
    if section.text:
        parts.append(f"<p>{html.escape(section.text)}</p>")
    parts.extend(_table(t) for t in section.tables)
    for caption, figure in section.figures:
        parts.append(f'<figure><img alt="{html.escape(caption)}" src="{figure_data_uri(figure)}">'
                     f"<figcaption>{html.escape(caption)}</figcaption></figure>")
    return "\n".join(parts)


def render_report(record: RunRecord, sections: Sequence[ReportSection] = ()) -> str:
    """The whole report page for `record`, with the procedure's `sections` after the summary."""
    outcome = record.outcome.value if record.outcome is not None else "ABORTED"
    summary = ReportTable(("run", "value"), (
        ("procedure", record.procedure), ("bench", record.bench), ("run id", record.run_id),
        ("started (UTC)", record.started_utc), ("finished (UTC)", record.finished_utc),
        ("bus", record.bus), ("clock", record.clock), ("seed", record.seed),
        ("simulated", record.simulated), ("software version", record.software_version)))
    parts = [f"<h1>{html.escape(record.procedure)}: "
             f'<span class="{outcome}">{outcome}</span></h1>']
    if record.reason:
        parts.append(f"<p>{html.escape(record.reason)}</p>")
    if record.failures:
        parts.append("<h2>Checks failed</h2><ul>" + "".join(
            f"<li>{html.escape(failure)}</li>" for failure in record.failures) + "</ul>")
    parts.append(_table(summary))
    parts.append("<h2>Measurements</h2>" + _table(measurement_table(record)))
    stats = jsonable(record.cycle_stats)
    if isinstance(stats, Mapping):
        parts.append("<h2>Cycles</h2>" + _table(_mapping_table("value", stats)))
    if record.bus_load:
        parts.append("<h2>Bus</h2>" + _table(_mapping_table("value", record.bus_load)))
    parts.extend(_section(s) for s in sections)
    title = html.escape(f"{record.procedure} {record.run_id}")
    return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{title}</title>"
            f"<style>{_STYLE}</style></head><body>{''.join(parts)}</body></html>\n")


def write_report(path: Path, record: RunRecord, procedure: Procedure) -> None:
    """Write report.html; a procedure whose sections fail still gets the summary page."""
    try:
        sections = procedure.report_sections()
    except Exception as error:  # the results are already on disk: never lose the page
        log.exception("report sections of %s failed", record.procedure)
        sections = (ReportSection("Report incomplete",
                                  f"the procedure's figures failed: {error}"),)
    path.write_text(render_report(record, sections), encoding="utf-8")
