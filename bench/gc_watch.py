"""The garbage collector during a real-time run: its heap frozen, its pauses counted.

After setup every object the run keeps (drivers, plant, recorder, config) is long-lived;
`gc.freeze()` moves them out of the collector's generations, so a collection in a cycle scans
only what the cycles allocate and cannot stall a SYNC scanning the whole heap. The
collections that still happen are timed through `gc.callbacks` and reported in the cycle
statistics: a SYNC that came late because of one is visible as such.
"""

from __future__ import annotations

import gc
import time


class GcWatch:
    """Freezes the heap on `start` and times every collection until `stop` (s)."""

    def __init__(self) -> None:
        self.collections = 0
        self.pause_total_s = 0.0
        self.pause_max_s = 0.0
        self._began: float | None = None
        self._running = False

    def start(self) -> None:
        """Collect once, freeze what survives, start timing collections."""
        if self._running:
            return
        gc.collect()
        gc.freeze()
        gc.callbacks.append(self._on_collection)
        self._running = True

    def stop(self) -> None:
        """Stop timing and give the frozen objects back to the collector."""
        if not self._running:
            return
        gc.callbacks.remove(self._on_collection)
        gc.unfreeze()
        self._running = False

    def _on_collection(self, phase: str, _info: dict[str, int]) -> None:
        """gc's callback: 'start' and 'stop' of each collection."""
        now = time.perf_counter()
        if phase == "start":
            self._began = now
        elif self._began is not None:
            pause = now - self._began
            self._began = None
            self.collections += 1
            self.pause_total_s += pause
            self.pause_max_s = max(self.pause_max_s, pause)
