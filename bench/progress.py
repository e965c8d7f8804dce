"""A one-line progress bar on the operator's terminal (stderr), redrawn at most 10 times a second.

Drawn only when the stream is a terminal, so captured stderr holds errors and nothing else.
"""

from __future__ import annotations

import time
from typing import TextIO

BAR_WIDTH = 30
MIN_REDRAW_S = 0.1
"""Shortest wall time between two redraws (s)."""


class ProgressBar:
    """`label [#####.....]  45 % step` on one line of `stream`."""

    def __init__(self, stream: TextIO, label: str) -> None:
        self._stream = stream
        self._label = label
        self._enabled = stream.isatty()
        self._last_draw = -MIN_REDRAW_S
        self._width = 0

    def update(self, fraction: float, step: str) -> None:
        """Show `fraction` (0..1) done and the current `step`."""
        now = time.monotonic()
        if not self._enabled or now - self._last_draw < MIN_REDRAW_S:
            return
        self._last_draw = now
        fraction = min(max(fraction, 0.0), 1.0)
        filled = round(fraction * BAR_WIDTH)
        line = (f"{self._label} [{'#' * filled}{'.' * (BAR_WIDTH - filled)}] "
                f"{fraction * 100:3.0f} % {step}")
        self._stream.write("\r" + line.ljust(self._width))
        self._stream.flush()
        self._width = len(line)

    def close(self) -> None:
        """Clear the line."""
        if self._enabled and self._width:
            self._stream.write("\r" + " " * self._width + "\r")
            self._stream.flush()
