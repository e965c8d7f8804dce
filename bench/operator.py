"""Who answers a procedure's operator prompts: the simulated plant, or a person at stdin."""

from __future__ import annotations

from typing import Protocol, TextIO

from protocols.errors import RunAbortedError
from sim.plant import Plant


class OperatorError(RunAbortedError):
    """No operator answered a prompt (stdin closed)."""


class Operator(Protocol):
    """Carries out an operator action a procedure asks for; returns the acknowledgement."""

    def answer(self, action: str, message: str) -> str:
        """Carry out `action` (described to a person by `message`)."""
        ...


class SimulatedOperator:
    """The simulated plant acknowledges every prompt itself (it clamps, hangs masses, ...)."""

    def __init__(self, plant: Plant) -> None:
        self._plant = plant

    def answer(self, action: str, message: str) -> str:
        """Let the plant carry out `action`."""
        return self._plant.operator_action(action)


class TerminalOperator:
    """A person at the bench: the prompt goes to `stderr`, Enter on `stdin` acknowledges it."""

    def __init__(self, stdin: TextIO, stderr: TextIO) -> None:
        self._input = stdin
        self._output = stderr

    def answer(self, action: str, message: str) -> str:
        """Show `message` and wait for a line on the input; its text (or 'done') is returned."""
        self._output.write(f"\n{message} [{action}] - press Enter when done: ")
        self._output.flush()
        line = self._input.readline()
        if not line:
            raise OperatorError(f"no operator answered the prompt {action!r} (stdin closed)")
        return line.strip() or "done"
