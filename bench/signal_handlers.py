"""Signal dispositions for the length of a block, in the main thread only.

Signals reach only the main thread of a process: a run or a sweep driven from another thread
(a sweep's worker, a test) gets no handlers and leaves the process's own alone.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType

Handler = Callable[[int, FrameType | None], object] | int | signal.Handlers
"""A Python handler (signum, frame), or signal.SIG_IGN / signal.SIG_DFL."""


@contextmanager
def signals_handled(handler: Handler, *signums: int) -> Iterator[None]:
    """`handler` for each of `signums` during the block, the previous ones restored after;
    nothing changes outside the main thread."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.signal(s, handler) for s in signums}
    try:
        yield
    finally:
        for signum, old in previous.items():
            signal.signal(signum, old)
