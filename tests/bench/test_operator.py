"""Operator prompts: a sentence to a person, the drives held with the cycle running while the
person acts, cancel and timeout; the simulated operator answers at once."""

from __future__ import annotations

import io
import os
import threading
import time

import pytest

from bench.operator import OperatorError, SimulatedOperator, TerminalOperator

MESSAGE = "Clamp the output shaft with the bar hanging (q = 0)."


class Holds:
    """Counts the hold cycles a prompt runs, with their wall times."""

    def __init__(self) -> None:
        self.times: list[float] = []

    def __call__(self) -> None:
        self.times.append(time.monotonic())


_WRITERS: list[io.TextIOWrapper] = []  # kept open: a closed pipe would read as the end


def piped_stdin(answer: str | None, after_s: float) -> io.TextIOWrapper:
    """A stdin on which `answer` arrives after `after_s` (s); None: it stays silent."""
    read_fd, write_fd = os.pipe()
    writer = os.fdopen(write_fd, "w")
    _WRITERS.append(writer)

    def type_it() -> None:
        writer.write(answer or "")
        writer.flush()
    if answer is not None:
        threading.Timer(after_s, type_it).start()
    return os.fdopen(read_fd)


def test_a_person_is_asked_in_a_sentence_while_the_drives_stay_held() -> None:
    shown, holds = io.StringIO(), Holds()
    operator = TerminalOperator(piped_stdin("\n", 0.3), shown, timeout_s=10.0)
    assert operator.answer("clamp_output", MESSAGE, holds, 0.01) == "done"
    assert MESSAGE in shown.getvalue() and "clamp_output" not in shown.getvalue()
    assert "c and Enter to cancel" in shown.getvalue()
    assert len(holds.times) >= 10  # ~30 cycles of 10 ms while the person acted
    # The hold runs at its 10 ms period, not blocked on the input: judged on the typical gap,
    # since a loaded 2-core machine may stall the whole process now and then (136 ms seen
    # with the suite's other worker running), which is the host's doing, not the prompt's.
    gaps = sorted(b - a for a, b in zip(holds.times, holds.times[1:], strict=False))
    assert gaps[len(gaps) // 2] < 0.02 and gaps[int(0.8 * len(gaps))] < 0.05


def test_a_person_can_cancel_a_prompt() -> None:
    operator = TerminalOperator(piped_stdin("c\n", 0.05), io.StringIO(), timeout_s=10.0)
    with pytest.raises(OperatorError, match=r"the operator cancelled: Clamp the output shaft"):
        operator.answer("clamp_output", MESSAGE, Holds(), 0.01)


def test_a_prompt_nobody_answers_aborts_after_its_timeout_holding_until_then() -> None:
    holds = Holds()
    operator = TerminalOperator(piped_stdin(None, 0.0), io.StringIO(), timeout_s=0.2)
    started = time.monotonic()
    with pytest.raises(OperatorError, match=r"no operator answer within 0.2 s to: Clamp the"):
        operator.answer("clamp_output", MESSAGE, holds, 0.01)
    assert 0.2 <= time.monotonic() - started < 2.0 and len(holds.times) >= 5


def test_a_closed_stdin_aborts_every_prompt() -> None:
    operator = TerminalOperator(io.StringIO(""), io.StringIO())
    for _ in range(2):
        with pytest.raises(OperatorError, match="stdin closed"):
            operator.answer("clamp_output", MESSAGE, Holds(), 0.01)


class _Fixture:
    """The part of a plant the simulated operator uses."""

    def operator_action(self, action: str) -> str:
        return f"{action} done"


def test_the_simulated_operator_answers_at_once_without_a_cycle() -> None:
    holds = Holds()
    operator = SimulatedOperator(_Fixture())  # type: ignore[arg-type]
    assert operator.answer("clamp_output", MESSAGE, holds, 0.01) == "clamp_output done"
    assert holds.times == []
