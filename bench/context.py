"""BenchContext: the RunContext the runtime hands a procedure (see procedures.base)."""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

from bench.clock import Clock
from bench.formatting import format_limits, format_number, format_uncertainty
from bench.limits import AppliedLimit
from bench.operator import Operator
from bench.progress import ProgressBar
from bench.run_record import (
    LIMITS_DECLARED,
    LIMITS_DEVICE,
    MeasurementResult,
    NotMeasured,
    RunRecord,
    jsonable,
)
from bench.signal_recorder import SignalRecorder

log = logging.getLogger(__name__)


class BenchContext:
    """Drivers, clock, recorder, prompts and the run record of one running procedure.

    Every measurement and fit goes into the record at once and `on_change` is called, so
    the runtime keeps results.json up to date as the run goes; steps, prompts and
    measurements are logged and become text events on the recording's timeline.
    """

    def __init__(self, *, params: Any, nodes: Mapping[str, Any], drives: Mapping[str, Any],
                 clock: Clock, recorder: SignalRecorder, record: RunRecord,
                 progress_bar: ProgressBar, operator: Operator, folder: Path,
                 limits: Mapping[str, AppliedLimit],
                 on_change: Callable[[], None] = lambda: None, dut: Any = None) -> None:
        self.params = params
        self.dut = dut
        self.nodes = nodes
        self.drives = drives
        self._clock = clock
        self._recorder = recorder
        self._record = record
        self._progress_bar = progress_bar
        self._operator = operator
        self._folder = folder
        self._limits = limits
        self._on_change = on_change
        self._drive_list = tuple(drives.values())
        self._step = ""

    @property
    def time_s(self) -> float:
        """Bench time (s): simulated seconds in lock-step, nominal SYNC time in real time."""
        return self._clock.time_s

    @property
    def cycle_period_s(self) -> float:
        """Communication cycle period (s)."""
        return self._clock.period_s

    def cycle(self) -> None:
        """Send every drive's RPDOs, then SYNC, then wait for this cycle's TPDOs."""
        for drive in self._drive_list:
            drive.send_rpdos()
        self._clock.cycle()

    def record(self, **signals: float | bool | str) -> None:
        """Record one row of signals (SI, unit in the name) at the current bench time."""
        self._recorder.record(self._clock.count, self._clock.time_s, signals)

    def event(self, text: str, level: str = "INFO") -> None:
        """Log `text` and put it on the recording's timeline at the current bench time."""
        log.log(logging.getLevelName(level), "%s", text)
        self._recorder.event(self._clock.time_s, self._clock.count, text, level)

    def progress(self, fraction: float, step: str) -> None:
        """Show progress (0..1) and the current step (a new step is also an event)."""
        self._progress_bar.update(fraction, step)
        if step != self._step:
            self._step = step
            self.event(f"step: {step} ({fraction:.0%})")

    def prompt(self, action: str, message: str, hold: Callable[[], object] | None = None
               ) -> str:
        """Have the operator (the simulated plant, or a person) carry out `action`; while a
        person acts, `hold` (default `cycle`) runs every cycle period."""
        self.event(f"prompt {action}: {message}")
        answer = self._operator.answer(action, message, hold or self.cycle,
                                       self._clock.period_s)
        self.event(f"prompt {action} answered: {answer}")
        return answer

    def measure(self, name: str, value: float,
                interval: tuple[float, float] | None = None, *,
                limits: tuple[float | None, float | None] | None = None) -> bool:
        """Take the declared measurement `name` (95 % `interval` if estimated), judged by
        `limits` (low, high) where the procedure works them out for the device at hand (a
        config [limits] override still wins), else by the applied ones; returns False only
        when a limit is set and not met."""
        applied = self._limits.get(name, None)
        if applied is None:
            raise KeyError(f"measurement {name!r} is not declared")
        declared, source = applied.measurement, applied.source
        if limits is not None and source == LIMITS_DECLARED:
            declared, source = replace(declared, low=limits[0], high=limits[1]), LIMITS_DEVICE
        result = MeasurementResult.take(declared, value, interval, source)
        self._record.measurements[name] = result
        parts = [f"measurement {name} = {format_number(result.value)}", result.unit,
                 format_uncertainty(result.value, result.half_width95),
                 f"limits {format_limits(result.low, result.high)}", result.verdict]
        self.event(" ".join(p for p in parts if p), "WARN" if result.passed is False else "INFO")
        self._on_change()
        return result.passed is not False

    def not_measured(self, name: str, reason: str) -> None:
        """Declare that measurement `name` could not be taken, and why (a sentence)."""
        applied = self._limits.get(name, None)
        if applied is None:
            raise KeyError(f"measurement {name!r} is not declared")
        declared = applied.measurement
        self._record.measurements.pop(name, None)
        self._record.not_measured[name] = NotMeasured(declared.unit, declared.low,
                                                      declared.high, reason)
        self.event(f"measurement {name} not measured: {reason}", "WARN")
        self._on_change()

    def fail(self, reason: str) -> None:
        """Fail the run for `reason` (a check across measurements, or a device under test
        that differs from its description); the measurements stay as taken."""
        if reason not in self._record.failures:
            self._record.failures.append(reason)
        self.event(f"check failed: {reason}", "WARN")
        self._on_change()

    def output_path(self, filename: str) -> Path:
        """Where the procedure writes its own data file `filename` in the run folder."""
        if Path(filename).name != filename:
            raise ValueError(f"{filename!r} is not a plain file name")
        return self._folder / filename

    def fit(self, name: str, result: object) -> None:
        """Store a fit result (dataclass or mapping with values and uncertainties)."""
        self._record.fits[name] = jsonable(result)
        log.info("fit %s: %s", name, self._record.fits[name])
        self._on_change()
