"""Ctrl-C and SIGTERM during a run: they interrupt the procedure, never the teardown.

While the procedure runs, SIGTERM raises `Interrupted` as Ctrl-C raises KeyboardInterrupt.
While the drives are being made safe and the run's records written, both are deferred: their
handlers only note them, and the first one noted is delivered once the block is done (or,
when the run is already ending for another reason, only logged).
"""

from __future__ import annotations

import logging
import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

log = logging.getLogger(__name__)

DEFERRED = (signal.SIGINT, signal.SIGTERM)


class Interrupted(KeyboardInterrupt):
    """Ctrl-C or SIGTERM while a run or `bench sim` was going."""


@contextmanager
def interrupts_raise() -> Iterator[None]:
    """SIGTERM raises Interrupted like Ctrl-C does, for the duration of the block (signals
    reach only the main thread: a run in another thread, e.g. a sweep's worker, has none)."""
    def handler(signum: int, _frame: object) -> None:
        raise Interrupted(signal.Signals(signum).name)
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextmanager
def signals_deferred(what: str, *, deliver: bool = True) -> Iterator[None]:
    """Hold SIGINT and SIGTERM while doing `what` (the block, named for the log); afterwards
    deliver the first one that came (its own handler then raises) if `deliver`, else only
    log it. Outside the main thread (where handlers cannot be set) the block just runs."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    noted: list[int] = []

    def note(signum: int, _frame: object) -> None:
        noted.append(signum)
        log.warning("%s while %s: %s first", signal.Signals(signum).name, what,
                    "deferred, finishing it" if deliver else "finishing it")

    previous = {signum: signal.signal(signum, note) for signum in DEFERRED}
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        if noted and deliver:
            signal.raise_signal(noted[0])
