"""Who answers a procedure's operator prompts: the simulated plant, or a person at stdin.

While a person is asked to act the bench does not stand still: the prompt's `hold` (one
cycle of the procedure's own control, which keeps the drives where they are) runs every
cycle period of wall time until the answer, so the drives stay held with the cycle running.
A person can cancel a prompt (the run aborts), and one nobody answers aborts after a timeout.
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable
from typing import Protocol, TextIO

from protocols.errors import RunAbortedError
from sim.plant import Plant

Hold = Callable[[], object]
"""One cycle that keeps the drives held (the procedure's control loop, or the bench cycle)."""
CANCEL = ("c", "cancel")
"""What a person types to cancel a prompt."""
PROMPT_TIMEOUT_S = 600.0
"""Default longest wait for a person's answer (s)."""


class OperatorError(RunAbortedError):
    """No operator answered a prompt (stdin closed, timeout) or the operator cancelled it."""


class Operator(Protocol):
    """Carries out an operator action a procedure asks for; returns the acknowledgement."""

    def answer(self, action: str, message: str, hold: Hold, cycle_period_s: float) -> str:
        """Carry out `action` (described to a person by `message`), running `hold` every
        `cycle_period_s` (s) while it waits."""
        ...


class SimulatedOperator:
    """The simulated plant acknowledges every prompt itself (it clamps, hangs masses, ...)
    at once: no cycle passes, so lock-step runs repeat."""

    def __init__(self, plant: Plant) -> None:
        self._plant = plant

    def answer(self, action: str, message: str, hold: Hold, cycle_period_s: float) -> str:
        """Let the plant carry out `action`."""
        return self._plant.operator_action(action)


class TerminalOperator:
    """A person at the bench: the prompt's sentence goes to `stderr`, Enter on `stdin`
    acknowledges it, `c` and Enter cancels it; without an answer within `timeout_s` (s) the
    run aborts. `stdin` is read by a helper thread, so the cycles go on while it waits."""

    def __init__(self, stdin: TextIO, stderr: TextIO,
                 timeout_s: float = PROMPT_TIMEOUT_S) -> None:
        self._input = stdin
        self._output = stderr
        self.timeout_s = timeout_s
        self._lines: queue.Queue[str | None] | None = None

    def answer(self, action: str, message: str, hold: Hold, cycle_period_s: float) -> str:
        """Show `message`, then hold the drives cycle by cycle until a line comes; its text
        (or 'done') is returned. OperatorError on cancel, timeout or a closed stdin."""
        self._output.write(f"\n{message}\n  Enter when done, c and Enter to cancel the run "
                           f"(it aborts after {self.timeout_s:g} s without an answer): ")
        self._output.flush()
        lines = self._reader()
        deadline = time.monotonic() + self.timeout_s
        next_cycle = time.monotonic()
        while True:
            try:
                line = lines.get(timeout=max(0.0, next_cycle - time.monotonic()))
            except queue.Empty:
                now = time.monotonic()
                if now > deadline:
                    raise OperatorError(f"no operator answer within {self.timeout_s:g} s to: "
                                        f"{message}") from None
                hold()
                next_cycle = max(next_cycle + cycle_period_s, now)
                continue
            if line is None:
                lines.put(None)  # closed for every later prompt too
                raise OperatorError(f"no operator answered (stdin closed): {message}")
            if line.strip().lower() in CANCEL:
                raise OperatorError(f"the operator cancelled: {message}")
            return line.strip() or "done"

    def _reader(self) -> queue.Queue[str | None]:
        """The lines of stdin as they come (None at its end), read by a daemon thread."""
        if self._lines is None:
            lines: queue.Queue[str | None] = queue.Queue()
            self._lines = lines

            def read() -> None:
                for line in iter(self._input.readline, ""):
                    lines.put(line)
                lines.put(None)

            threading.Thread(target=read, name="operator-stdin", daemon=True).start()
        return self._lines
