"""What a procedure contributes to its run's report: sections of text, tables and figures.

The runtime renders them (bench/report.py) after the summary and measurement tables; a
procedure builds them from what it measured, after its run, with matplotlib figures.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def new_figure(**options: object) -> Figure:
    """A matplotlib Figure (keyword options as Figure's, e.g. figsize in inches).

    matplotlib is imported on the first figure, not with the procedure, so listing and
    showing procedures does not pay for it.
    """
    from matplotlib.figure import Figure

    return Figure(**options)  # type: ignore[arg-type]


@dataclass(frozen=True)
class ReportTable:
    """A table for the report: a header row and rows of cells (numbers are formatted)."""

    header: tuple[str, ...]
    rows: tuple[tuple[object, ...], ...]
    caption: str = ""


@dataclass(frozen=True)
class ReportSection:
    """A procedure's part of the report: text, tables and figures under one heading."""

    title: str
    text: str = ""
    tables: tuple[ReportTable, ...] = ()
    figures: tuple[tuple[str, Figure], ...] = field(default=())
    """(caption, figure) pairs."""
