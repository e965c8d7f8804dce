"""Progress of a run for the person at the bench.

On a terminal (stderr a tty): a rich progress bar with the procedure, the fraction done,
elapsed time, the time left (from the fraction the procedure's schedule reports) and the
current step, redrawn in place. Otherwise (a pipe, a CI log, a file): one plain line per new
step on `lines` (stdout), at most one a second, so captured stderr still holds warnings and
errors only.
"""

from __future__ import annotations

import time
from typing import Any, TextIO

MIN_LINE_S = 1.0
"""Shortest wall time between two progress lines when not on a terminal (s)."""


def eta_s(fraction: float, elapsed_s: float) -> float | None:
    """Wall time left (s) if the rest goes at the pace so far; None before any progress."""
    if fraction <= 0.0 or elapsed_s <= 0.0:
        return None
    return max(0.0, elapsed_s * (1.0 - fraction) / fraction)


def _clock(seconds: float | None) -> str:
    if seconds is None:
        return "--:--"
    minutes, secs = divmod(round(seconds), 60)
    return f"{minutes // 60}:{minutes % 60:02d}:{secs:02d}" if minutes >= 60 \
        else f"{minutes:02d}:{secs:02d}"


class ProgressBar:
    """Progress of one run: a bar on a terminal `stream`, else lines on `lines`."""

    def __init__(self, stream: TextIO, label: str, lines: TextIO | None = None) -> None:
        self._label = label
        self._lines = lines
        self._started = time.monotonic()
        self._last_line = -MIN_LINE_S
        self._step = ""
        self._pending: tuple[float, str] | None = None
        self._bar: Any = None
        self._task: Any = None
        if stream.isatty():
            self._start_bar(stream)

    def _start_bar(self, stream: TextIO) -> None:
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            Progress,
            TaskProgressColumn,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self._bar = Progress(TextColumn("[bold]{task.description}"), BarColumn(),
                             TaskProgressColumn(), TimeElapsedColumn(),
                             TextColumn("eta"), TimeRemainingColumn(),
                             TextColumn("{task.fields[step]}"),
                             console=Console(file=stream), transient=True,
                             refresh_per_second=10)
        self._task = self._bar.add_task(self._label, total=1.0, step="")
        self._bar.start()

    def update(self, fraction: float, step: str) -> None:
        """Show `fraction` (0..1) done and the current `step`."""
        fraction = min(max(fraction, 0.0), 1.0)
        if self._bar is not None:
            self._bar.update(self._task, completed=fraction, step=step)
            return
        if self._lines is None:
            return
        if step != self._step:
            self._step = step
            self._pending = (fraction, step)
        now = time.monotonic()
        if self._pending is not None and now - self._last_line >= MIN_LINE_S:
            self._write_line(*self._pending, now)

    def _write_line(self, fraction: float, step: str, now: float) -> None:
        assert self._lines is not None
        elapsed = now - self._started
        self._lines.write(f"{self._label}: {fraction * 100:3.0f} %  {_clock(elapsed)} elapsed, "
                          f"eta {_clock(eta_s(fraction, elapsed))}  {step}\n")
        self._lines.flush()
        self._last_line = now
        self._pending = None

    def close(self) -> None:
        """Take the bar off the terminal; in line mode, write the last step not yet shown."""
        if self._bar is not None:
            self._bar.stop()
        elif self._pending is not None and self._lines is not None:
            self._write_line(*self._pending, time.monotonic())
