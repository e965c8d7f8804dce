"""The run record: the one object every output of a run (results.json, index) derives from."""

from __future__ import annotations

import dataclasses
import enum
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from procedures.base import Measurement
from protocols.errors import EXIT_ABORTED, EXIT_FAIL, EXIT_PASS


class Outcome(enum.StrEnum):
    """How a run ended: limits met, a limit failed, or the run was cut short."""

    PASS = "PASS"
    FAIL = "FAIL"
    ABORTED = "ABORTED"


EXIT_CODES = {Outcome.PASS: EXIT_PASS, Outcome.FAIL: EXIT_FAIL, Outcome.ABORTED: EXIT_ABORTED}
"""The `bench run` exit code of each outcome."""


@dataclass(frozen=True)
class MeasurementResult:
    """A taken measurement: value and unit with the declared limits and the verdict."""

    value: float
    unit: str
    low: float | None
    high: float | None
    passed: bool

    @classmethod
    def take(cls, declared: Measurement, value: float) -> MeasurementResult:
        """Judge `value` against the declaration `declared`."""
        return cls(float(value), declared.unit, declared.low, declared.high,
                   declared.passed(float(value)))


@dataclass(frozen=True)
class NotMeasured:
    """A declared measurement that could not be taken: its unit and limits, and why not."""

    unit: str
    low: float | None
    high: float | None
    reason: str


def jsonable(value: object) -> object:
    """`value` (dataclasses, pydantic models, numpy values, mappings) as JSON-ready data.

    Non-finite floats become None, since JSON has no NaN or infinity.
    """
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return jsonable(dataclasses.asdict(value))
    if hasattr(value, "model_dump"):
        return jsonable(value.model_dump(mode="json"))
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, list | tuple):
        return [jsonable(item) for item in value]
    if isinstance(value, np.generic):
        return jsonable(value.item())
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


@dataclass
class RunRecord:
    """Everything known about one run, filled in as the run goes."""

    run_id: str
    procedure: str
    bench: str
    started_utc: str
    seed: int
    simulated: bool
    software_version: str
    bus: str
    clock: str
    outcome: Outcome | None = None
    reason: str = ""
    finished_utc: str = ""
    measurements: dict[str, MeasurementResult] = field(default_factory=dict)
    not_measured: dict[str, NotMeasured] = field(default_factory=dict)
    """Declared measurements that could not be taken, with why (not a limit failure)."""
    failures: list[str] = field(default_factory=list)
    """Checks the procedure failed (two estimates that disagree, a device under test that
    differs from its description), each a sentence."""
    fits: dict[str, object] = field(default_factory=dict)
    cycle_stats: object = None
    bus_load: dict[str, object] = field(default_factory=dict)
    frames: dict[str, int] = field(default_factory=dict)
    sim_truth: object = None

    def finish(self, declared: tuple[Measurement, ...], aborted: str | None) -> Outcome:
        """Set the outcome: ABORTED with the reason; FAIL if a check failed, a limit failed,
        or a measurement was not measured (with its reason) or never taken."""
        missing = [m.name for m in declared
                   if m.name not in self.measurements and m.name not in self.not_measured]
        failed = [name for name, m in self.measurements.items() if not m.passed]
        if aborted is not None:
            self.outcome, self.reason = Outcome.ABORTED, aborted
        elif self.failures or failed or self.not_measured or missing:
            self.outcome = Outcome.FAIL
            self.reason = "; ".join([*self.failures,
                                     *(f"{n} outside its limits" for n in failed),
                                     *(f"{n} not measured: {m.reason}"
                                       for n, m in self.not_measured.items()),
                                     *(f"{n} not taken" for n in missing)])
        else:
            self.outcome, self.reason = Outcome.PASS, ""
        return self.outcome

    def to_json(self) -> str:
        """results.json text."""
        document: dict[str, Any] = jsonable(dataclasses.asdict(self))  # type: ignore[assignment]
        if not self.simulated:
            document.pop("sim_truth")
        return json.dumps(document, indent=2, allow_nan=False) + "\n"
