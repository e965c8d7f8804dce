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
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager, contextmanager
from types import FrameType

log = logging.getLogger(__name__)

DEFERRED = (signal.SIGINT, signal.SIGTERM)


class Interrupted(KeyboardInterrupt):
    """Ctrl-C or SIGTERM while a run or `bench sim` was going."""


Handler = Callable[[int, FrameType | None], object] | int | signal.Handlers
"""A Python handler (signum, frame), or signal.SIG_IGN / signal.SIG_DFL."""


@contextmanager
def signals_handled(handler: Handler, *signums: int) -> Iterator[None]:
    """`handler` for each of `signums` during the block, the previous ones restored after.
    Signals reach only the main thread: elsewhere (a sweep's worker thread, a test) nothing
    changes and the block just runs."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.signal(s, handler) for s in signums}
    try:
        yield
    finally:
        for signum, old in previous.items():
            signal.signal(signum, old)


def _raise_interrupted(signum: int, _frame: object) -> None:
    raise Interrupted(signal.Signals(signum).name)


def interrupts_raise() -> AbstractContextManager[None]:
    """SIGTERM raises Interrupted like Ctrl-C does, for the duration of the block."""
    return signals_handled(_raise_interrupted, signal.SIGTERM)


@contextmanager
def signals_deferred(what: str, *, deliver: bool = True) -> Iterator[None]:
    """Hold SIGINT and SIGTERM while doing `what` (the block, named for the log); afterwards
    deliver the first one that came (its own handler then raises) if `deliver`, else only
    log it. Outside the main thread (where handlers cannot be set) the block just runs."""
    noted: list[int] = []

    def note(signum: int, _frame: object) -> None:
        noted.append(signum)
        log.warning("%s while %s: %s first", signal.Signals(signum).name, what,
                    "deferred, finishing it" if deliver else "finishing it")

    try:
        with signals_handled(note, *DEFERRED):
            yield
    finally:
        if noted and deliver:
            signal.raise_signal(noted[0])
