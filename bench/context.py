"""BenchContext: the RunContext the runtime hands a procedure (see procedures.base)."""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

from bench.clock import Clock
from bench.operator import Operator
from bench.progress import ProgressBar
from bench.run_record import MeasurementResult, NotMeasured, RunRecord, jsonable
from bench.signal_recorder import SignalRecorder
from procedures.base import Procedure

log = logging.getLogger(__name__)


class BenchContext:
    """Drivers, clock, recorder, prompts and the run record of one running procedure."""

    def __init__(self, *, procedure: Procedure, params: Any, nodes: Mapping[str, Any],
                 drives: Mapping[str, Any], clock: Clock, recorder: SignalRecorder,
                 record: RunRecord, progress_bar: ProgressBar, operator: Operator,
                 folder: Path, dut: Any = None) -> None:
        self.params = params
        self.dut = dut
        self.nodes = nodes
        self.drives = drives
        self._procedure = procedure
        self._clock = clock
        self._recorder = recorder
        self._record = record
        self._progress_bar = progress_bar
        self._operator = operator
        self._folder = folder
        self._drive_list = tuple(drives.values())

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

    def record(self, **signals: float) -> None:
        """Record one row of signals (SI, unit in the name) at the current bench time."""
        self._recorder.record(self._clock.count, self._clock.time_s, signals)

    def progress(self, fraction: float, step: str) -> None:
        """Show progress (0..1) and the current step."""
        self._progress_bar.update(fraction, step)

    def prompt(self, action: str, message: str) -> str:
        """Have the operator (the simulated plant, or a person) carry out `action`."""
        log.info("prompt %s: %s", action, message)
        answer = self._operator.answer(action, message)
        log.info("prompt %s answered: %s", action, answer)
        return answer

    def measure(self, name: str, value: float,
                limits: tuple[float | None, float | None] | None = None) -> bool:
        """Take the declared measurement `name`, judged by `limits` (low, high) where the
        procedure works them out for the device at hand, else by the declared ones; returns
        whether it is within them."""
        declared = self._procedure.measurement(name)
        if limits is not None:
            declared = replace(declared, low=limits[0], high=limits[1])
        result = MeasurementResult.take(declared, value)
        self._record.measurements[name] = result
        log.info("measurement %s = %s (%s)", name, f"{result.value:.6g} {result.unit}".strip(),
                 "pass" if result.passed else "FAIL")
        return result.passed

    def not_measured(self, name: str, reason: str) -> None:
        """Declare that measurement `name` could not be taken, and why (a sentence)."""
        declared = self._procedure.measurement(name)
        self._record.measurements.pop(name, None)
        self._record.not_measured[name] = NotMeasured(declared.unit, declared.low,
                                                      declared.high, reason)
        log.warning("measurement %s not measured: %s", name, reason)

    def fail(self, reason: str) -> None:
        """Fail the run for `reason` (a check across measurements, or a device under test
        that differs from its description); the measurements stay as taken."""
        if reason not in self._record.failures:
            self._record.failures.append(reason)
        log.warning("check failed: %s", reason)

    def output_path(self, filename: str) -> Path:
        """Where the procedure writes its own data file `filename` in the run folder."""
        if Path(filename).name != filename:
            raise ValueError(f"{filename!r} is not a plain file name")
        return self._folder / filename

    def fit(self, name: str, result: object) -> None:
        """Store a fit result (dataclass or mapping with values and uncertainties)."""
        self._record.fits[name] = jsonable(result)
        log.info("fit %s: %s", name, self._record.fits[name])
