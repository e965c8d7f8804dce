"""How numbers, intervals and plain-text tables look wherever a run is shown: the report,
the summary after a run, `bench runs` and `bench compare` (one convention everywhere)."""

from __future__ import annotations

import math
from collections.abc import Sequence

DASH = "—"
SIGNIFICANT = 4


def format_number(value: object) -> str:
    """Integers (and whole floats of counts) as integers, other numbers with four
    significant digits (seven when four would round them to a whole number), None and
    non-finite numbers as a dash, other values as text."""
    if value is None:
        return DASH
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            return DASH
        if value.is_integer() and abs(value) < 1e15:
            return str(int(value))
        text = f"{value:.{SIGNIFICANT}g}"
        if float(text).is_integer():  # 0.99998 is not 1: show the digits that differ
            text = f"{value:.{SIGNIFICANT + 3}g}"
        return text
    return str(value)


def format_uncertainty(value: float, half_width: float | None) -> str:
    """`± h (r %)`: the 95 % half-width, absolute and relative to `value`; a dash without."""
    if half_width is None or not math.isfinite(half_width):
        return DASH
    relative = f" ({100.0 * half_width / abs(value):.2g} %)" if value else ""
    return f"± {half_width:.2g}{relative}"


def format_limits(low: float | None, high: float | None) -> str:
    """`[low, high]` with an empty side for no limit; a dash when neither is set."""
    if low is None and high is None:
        return DASH
    return f"[{'' if low is None else format_number(low)}, " \
           f"{'' if high is None else format_number(high)}]"


def text_table(header: Sequence[str], rows: Sequence[Sequence[object]],
               numeric: Sequence[bool] | None = None) -> str:
    """An aligned plain-text table: numbers right-aligned, text left-aligned."""
    cells = [[format_number(c) if not isinstance(c, str) else c for c in row] for row in rows]
    widths = [max([len(h), *(len(r[i]) for r in cells)]) for i, h in enumerate(header)]
    right = list(numeric) if numeric is not None else [
        bool(rows) and all((isinstance(r[i], int | float) and not isinstance(r[i], bool))
                           or r[i] is None for r in rows) for i in range(len(header))]

    def line(values: Sequence[str]) -> str:
        return "  ".join(v.rjust(w) if r else v.ljust(w)
                         for v, w, r in zip(values, widths, right, strict=True)).rstrip()

    return "\n".join([line(header), line(["-" * w for w in widths]), *map(line, cells)])
