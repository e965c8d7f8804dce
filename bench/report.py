"""The characterisation report: report.html (self-contained) and report.pdf beside it.

Both are rendered from the run record and the procedure's sections (text, tables, figures).
The sections are kept in the run folder as data (report/sections.json and one SVG per
figure), so `bench report RUN` renders both files again from the folder alone. Page order:
a header with the run's metadata and a table of contents, the measurements (value, 95 %
interval absolute and relative, limits and where they came from, verdict, and the plant's
truth for simulated runs), the procedure's sections, then the run statistics (cycles, bus).
Figures are SVG (vector in the browser and in the PDF; a cloud of thousands of markers is an
image inside its SVG, so the PDF renders in a fraction of a second); the PDF keeps every
heading on the page of what follows it.
"""

from __future__ import annotations

import base64
import html
import io
import json
import logging
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from bench.formatting import DASH, format_limits, format_number, format_uncertainty
from bench.run_folder import RunFolder, write_atomic
from bench.run_record import LIMITS_DECLARED, Outcome, RunRecord, jsonable
from procedures.reporting import ReportSection, ReportTable

if TYPE_CHECKING:
    from matplotlib.figure import Figure

log = logging.getLogger(__name__)

SECTIONS_DIR = "report"
SECTIONS_FILE = "sections.json"

_STYLE = """
@page { size: A4; margin: 14mm 12mm 16mm;
        @bottom-right { content: "page " counter(page) " of " counter(pages);
                        font-size: 8pt; color: #666; } }
body { font-family: "DejaVu Sans", system-ui, sans-serif; margin: 2em auto; max-width: 70em;
       color: #222; line-height: 1.35; }
@media print { body { margin: 0; max-width: none; font-size: 9pt; }
               table { font-size: 7pt; max-width: 100%; }
               th, td { padding: 0.1em 0.3em; } }
h1 { margin-bottom: 0.2em; } h2 { border-bottom: 1px solid #ccc; padding-bottom: 0.2em;
     margin-top: 1.6em; }
h1, h2, h3, caption { break-after: avoid; page-break-after: avoid; }
section.block { break-inside: avoid; page-break-inside: avoid; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em; font-size: 0.92em; }
tr { break-inside: avoid; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.5em; text-align: right; }
th { background: #f3f3f3; } td.name, th.name { text-align: left; }
caption { caption-side: top; text-align: left; color: #555; padding-bottom: 0.2em; }
.PASS { color: #176b1f; font-weight: bold; } .FAIL { color: #b00020; font-weight: bold; }
.ABORTED, .INCOMPLETE, .RUNNING { color: #a65b00; font-weight: bold; }
figure { margin: 1em 0; break-inside: avoid; page-break-inside: avoid; }
figcaption { color: #555; font-size: 0.9em; }
img { max-width: 100%; } nav ol { columns: 2; }
table.meta td, table.meta th { text-align: left; }
"""


@dataclass(frozen=True)
class StoredFigure:
    """A figure of a stored section: its caption and SVG text."""

    caption: str
    svg: str


@dataclass(frozen=True)
class StoredSection:
    """A procedure's section as the run folder keeps it."""

    title: str
    text: str
    tables: tuple[ReportTable, ...]
    figures: tuple[StoredFigure, ...]


DENSE_MARKERS = 200
"""Markers in one artist above which it is drawn as an image inside the SVG."""
RASTER_DPI = 200
"""Resolution (dots per inch) of those images: sharp on paper, small in the file."""


def _rasterize_dense_markers(figure: Figure) -> None:
    """Draw clouds of markers as images: an SVG <use> per marker (thousands for a ramp's
    samples) makes the PDF take seconds per figure; axes, lines and text stay vector."""
    import numpy as np

    for axes in figure.axes:
        for line in axes.get_lines():
            if line.get_marker() not in (None, "None", "", " ") and np.size(
                    line.get_xdata()) > DENSE_MARKERS:
                line.set_rasterized(True)
        for collection in axes.collections:
            if np.shape(collection.get_offsets())[0] > DENSE_MARKERS:
                collection.set_rasterized(True)


def figure_svg(figure: Figure) -> str:
    """The figure as SVG text (text kept as text, so it stays sharp and searchable)."""
    import matplotlib

    _rasterize_dense_markers(figure)
    buffer = io.StringIO()
    with matplotlib.rc_context({"svg.fonttype": "none", "font.family": "DejaVu Sans"}):
        figure.savefig(buffer, format="svg", bbox_inches="tight", dpi=RASTER_DPI)
    return buffer.getvalue()


def store_sections(folder: Path, sections: Sequence[ReportSection]) -> list[StoredSection]:
    """Keep `sections` in the run folder (sections.json and one SVG per figure)."""
    directory = folder / SECTIONS_DIR
    directory.mkdir(exist_ok=True)
    stored, document = [], []
    for s, section in enumerate(sections, start=1):
        figures = []
        entries = []
        for f, (caption, figure) in enumerate(section.figures, start=1):
            name = f"figure-{s:02d}-{f:02d}.svg"
            svg = figure_svg(figure)
            write_atomic(directory / name, svg)
            figures.append(StoredFigure(caption, svg))
            entries.append({"caption": caption, "file": name})
        stored.append(StoredSection(section.title, section.text, section.tables,
                                    tuple(figures)))
        document.append({"title": section.title, "text": section.text,
                         "tables": jsonable(section.tables), "figures": entries})
    write_atomic(directory / SECTIONS_FILE, json.dumps(document, indent=1) + "\n")
    return stored


def load_sections(folder: Path) -> list[StoredSection]:
    """The sections a run folder keeps (none when it has none)."""
    directory = folder / SECTIONS_DIR
    path = directory / SECTIONS_FILE
    if not path.exists():
        return []
    sections = []
    for entry in json.loads(path.read_text(encoding="utf-8")):
        tables = tuple(ReportTable(tuple(t["header"]), tuple(tuple(r) for r in t["rows"]),
                                   t.get("caption", "")) for t in entry["tables"])
        figures = tuple(StoredFigure(f["caption"], (directory / f["file"]).read_text(
            encoding="utf-8")) for f in entry["figures"])
        sections.append(StoredSection(entry["title"], entry["text"], tables, figures))
    return sections


def _cell(value: object, first: bool) -> str:
    return f'<td class="{"name" if first else ""}">{html.escape(format_number(value))}</td>'


def _table(table: ReportTable, css: str = "") -> str:
    header = "".join(f'<th class="{"name" if i == 0 else ""}">{html.escape(h)}</th>'
                     for i, h in enumerate(table.header))
    body = "".join("<tr>" + "".join(_cell(c, i == 0) for i, c in enumerate(row)) + "</tr>"
                   for row in table.rows)
    caption = f"<caption>{html.escape(table.caption)}</caption>" if table.caption else ""
    return f'<table class="{css}">{caption}<tr>{header}</tr>{body}</table>'


def _truth_value(truth: object, name: str) -> float | None:
    if isinstance(truth, Mapping):
        value = truth.get(name)
        if isinstance(value, int | float) and not isinstance(value, bool):
            return float(value)
    return None


def measurement_table(record: RunRecord) -> ReportTable:
    """Measurements: value, unit, 95 % interval, limits and their source, verdict, and the
    plant's truth with the relative error when simulated; then those that could not be
    taken, "not measured: reason" as their verdict."""
    rows: list[tuple[object, ...]] = []
    for name, m in record.measurements.items():
        truth = _truth_value(record.sim_truth, name) if record.simulated else None
        error = (100.0 * (m.value - truth) / truth) if truth not in (None, 0.0) else None
        rows.append((name, m.value, m.unit or DASH, format_uncertainty(m.value, m.half_width95),
                     format_limits(m.low, m.high), m.limits_source, m.verdict, truth,
                     None if error is None else f"{error:+.2f}"))
    for name, missing in record.not_measured.items():
        truth = _truth_value(record.sim_truth, name) if record.simulated else None
        rows.append((name, DASH, missing.unit or DASH, DASH,
                     format_limits(missing.low, missing.high), LIMITS_DECLARED,
                     f"not measured: {missing.reason}", truth, DASH))
    return ReportTable(("measurement", "value", "unit", "95 % interval (± abs, rel)",
                        "limits [low, high]", "limits from", "verdict",
                        "plant truth (unit of value)", "error (%)"), tuple(rows))


def _mapping_table(mapping: Mapping[str, object], unit_of: Callable[[str], str]
                   ) -> ReportTable:
    return ReportTable(("quantity", "value", "unit"), tuple(
        (k, v, unit_of(k) or DASH) for k, v in mapping.items()
        if not isinstance(v, Mapping | list)))


def _anchor(title: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", title.lower()).strip("-") or "section"


def _figure(figure: StoredFigure) -> str:
    uri = "data:image/svg+xml;base64," + base64.b64encode(figure.svg.encode()).decode()
    return (f'<figure><img alt="{html.escape(figure.caption)}" src="{uri}">'
            f"<figcaption>{html.escape(figure.caption)}</figcaption></figure>")


def _section(section: StoredSection, anchor: str) -> str:
    """A section: the heading is kept with its text and first table or figure."""
    first: list[str] = []
    rest: list[str] = []
    parts = [_table(t) for t in section.tables] + [_figure(f) for f in section.figures]
    if parts:
        first.append(parts[0])
        rest = parts[1:]
    text = f"<p>{html.escape(section.text)}</p>" if section.text else ""
    return (f'<section class="block" id="{anchor}"><h2>{html.escape(section.title)}</h2>'
            f"{text}{''.join(first)}</section>" + "".join(rest))


def _header(record: RunRecord) -> str:
    meta = record.metadata
    outcome = record.outcome.value
    rows = (("procedure", record.procedure), ("DUT", meta.dut or DASH),
            ("operator", meta.operator or DASH), ("station", meta.station or DASH),
            ("host", meta.host or DASH), ("run id", record.run_id),
            ("bench", record.bench), ("started (UTC)", record.started_utc),
            ("finished (UTC)", record.finished_utc or DASH), ("bus", record.bus),
            ("clock", record.clock), ("seed", record.seed),
            ("simulated", "yes" if record.simulated else "no"),
            ("software version", record.software_version),
            ("git commit", meta.git_commit or DASH))
    table = "".join(f"<tr><th>{html.escape(k)}</th><td>{html.escape(format_number(v))}</td>"
                    "</tr>" for k, v in rows)
    reason = f"<p>{html.escape(record.reason)}</p>" if record.reason else ""
    dut = f" — {html.escape(meta.dut)}" if meta.dut else ""
    return (f'<h1>{html.escape(record.procedure)}{dut}: <span class="{outcome}">{outcome}'
            f'</span></h1>{reason}<table class="meta">{table}</table>')


def render_report(record: RunRecord, sections: Sequence[StoredSection] = (),
                  note: str = "") -> str:
    """The whole report page for `record` with the procedure's `sections`."""
    from bench.signal_names import unit_of

    blocks: list[tuple[str, str]] = [("Measurements", _table(measurement_table(record)))]
    anchors = ["measurements"]
    body_sections = []
    for section in sections:
        anchor = _anchor(section.title)
        while anchor in anchors:
            anchor += "-2"
        anchors.append(anchor)
        body_sections.append(_section(section, anchor))
    stats = jsonable(record.cycle_stats)
    statistics = []
    if isinstance(stats, Mapping):
        statistics.append(("Cycles", _table(_mapping_table(stats, unit_of))))
    if record.bus_load:
        statistics.append(("Bus", _table(_mapping_table(record.bus_load, unit_of))))
    toc = [("measurements", "Measurements"),
           *((a, s.title) for a, s in zip(anchors[1:], sections, strict=True)),
           *((_anchor("run " + t), f"Run statistics: {t.lower()}") for t, _ in statistics)]
    nav = "<nav><h2>Contents</h2><ol>" + "".join(
        f'<li><a href="#{a}">{html.escape(t)}</a></li>' for a, t in toc) + "</ol></nav>"
    parts = [_header(record)]
    if note:
        parts.append(f"<p><strong>{html.escape(note)}</strong></p>")
    if record.failures:
        parts.append("<h2>Checks failed</h2><ul>" + "".join(
            f"<li>{html.escape(failure)}</li>" for failure in record.failures) + "</ul>")
    parts.append(nav)
    parts += [f'<section class="block" id="measurements"><h2>{t}</h2>{b}</section>'
              for t, b in blocks]
    parts += body_sections
    parts += [f'<section class="block" id="{_anchor("run " + t)}"><h2>Run statistics: '
              f"{t.lower()}</h2>{b}</section>" for t, b in statistics]
    title = html.escape(f"{record.procedure} {record.run_id}")
    return (f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>{title}"
            f"</title><style>{_STYLE}</style></head><body>{''.join(parts)}</body></html>\n")


def write_pdf(page: str, path: Path) -> None:
    """Render the report page as PDF with WeasyPrint (vector figures, paged tables)."""
    import warnings

    logging.getLogger("weasyprint").setLevel(logging.ERROR)
    logging.getLogger("fontTools").setLevel(logging.ERROR)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # optional HarfBuzz-Subset
        from weasyprint import HTML

        temporary = path.with_name(f".{path.name}.tmp")
        HTML(string=page).write_pdf(temporary)
    temporary.replace(path)


def render_files(folder: RunFolder, record: RunRecord, sections: Sequence[StoredSection],
                 note: str = "") -> None:
    """Write report.html and report.pdf of `record` with `sections`."""
    page = render_report(record, sections, note)
    write_atomic(folder.report, page)
    write_pdf(page, folder.report_pdf)


def write_reports(folder: RunFolder, record: RunRecord,
                  sections_of: Callable[[], tuple[ReportSection, ...]],
                  render: bool = True) -> None:
    """Keep the procedure's sections in the folder, then write report.html and report.pdf
    (unless not `render`: `bench report RUN` renders them from the folder later); a
    procedure whose sections fail still gets the summary page."""
    note = ""
    try:
        stored = store_sections(folder.path, sections_of())
    except Exception as error:  # the results are already on disk: never lose the page
        log.exception("report sections of %s failed", record.procedure)
        stored = [StoredSection("Report incomplete",
                                f"the procedure's figures failed: {error}", (), ())]
    if not render:
        return
    if record.outcome in (Outcome.RUNNING, Outcome.INCOMPLETE):
        note = "This run did not finish: the report shows what its folder holds."
    render_files(folder, record, stored, note)


def rebuild_reports(folder: RunFolder) -> RunRecord:
    """`bench report RUN`: report.html and report.pdf again from the folder alone."""
    record = RunRecord.from_json(folder.results.read_text(encoding="utf-8"))
    note = ("" if record.finished else
            "This run did not finish: the report shows what its folder holds.")
    render_files(folder, record, load_sections(folder.path), note)
    return record
