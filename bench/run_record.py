"""The run record: the one object every output of a run (results.json, signals metadata,
report, index, comparison) derives from.

Measurement uncertainty has one convention here: a 95 % interval (low, high) in the
measurement's unit, or none. Procedures give it with `ctx.measure(name, value,
interval=(low, high))`; the report shows it as a half-width, absolute and relative.
"""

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
    """How a run ended: limits met, a limit failed, cut short; or not ended (yet).

    RUNNING is what results.json says while the run goes; a folder still saying RUNNING
    whose process is gone is INCOMPLETE (killed, power lost): its record holds what had been
    written by then.
    """

    PASS = "PASS"
    FAIL = "FAIL"
    ABORTED = "ABORTED"
    RUNNING = "RUNNING"
    INCOMPLETE = "INCOMPLETE"


EXIT_CODES = {Outcome.PASS: EXIT_PASS, Outcome.FAIL: EXIT_FAIL, Outcome.ABORTED: EXIT_ABORTED,
              Outcome.RUNNING: EXIT_ABORTED, Outcome.INCOMPLETE: EXIT_ABORTED}
"""The `bench run` exit code of each outcome."""

LIMITS_DECLARED = "procedure"
"""`limits_source` of a measurement judged by the limits its procedure declares."""
LIMITS_DEVICE = "procedure, for this device"
"""`limits_source` of a measurement judged by limits its procedure worked out for the device
at hand (e.g. a repeatability limit in the motor increments the described gearing resolves)."""


@dataclass(frozen=True)
class MeasurementResult:
    """A taken measurement: value and unit, its 95 % interval (None: not estimated), the
    limits it was judged by and where they came from, and the verdict (None: no limits)."""

    value: float
    unit: str
    low: float | None
    high: float | None
    passed: bool | None
    interval95: tuple[float, float] | None = None
    limits_source: str = LIMITS_DECLARED

    @classmethod
    def take(cls, declared: Measurement, value: float,
             interval95: tuple[float, float] | None = None,
             limits_source: str = LIMITS_DECLARED) -> MeasurementResult:
        """Judge `value` against the declaration `declared` (limits possibly overridden)."""
        has_limits = declared.low is not None or declared.high is not None
        interval = None if interval95 is None else (float(interval95[0]), float(interval95[1]))
        return cls(float(value), declared.unit, declared.low, declared.high,
                   declared.passed(float(value)) if has_limits else None, interval,
                   limits_source)

    @property
    def has_limits(self) -> bool:
        """True when a low or high limit was set."""
        return self.low is not None or self.high is not None

    @property
    def verdict(self) -> str:
        """PASS, FAIL, or an em dash for a measurement without limits."""
        return "—" if self.passed is None else ("PASS" if self.passed else "FAIL")

    @property
    def half_width95(self) -> float | None:
        """Half the width of the 95 % interval (unit of the value), None without one."""
        if self.interval95 is None:
            return None
        return 0.5 * (self.interval95[1] - self.interval95[0])

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> MeasurementResult:
        """A measurement as results.json holds it."""
        interval = data.get("interval95")
        return cls(_number(data["value"]), data.get("unit", ""), data.get("low"),
                   data.get("high"), data.get("passed"),
                   None if interval is None else (_number(interval[0]), _number(interval[1])),
                   data.get("limits_source", LIMITS_DECLARED))


def _number(value: object) -> float:
    """A JSON number, None (JSON's stand-in for NaN) as NaN."""
    return math.nan if value is None else float(value)  # type: ignore[arg-type]


@dataclass(frozen=True)
class RunMetadata:
    """Who and what a run was about: device under test, operator, station, host, the
    project's git commit where the software runs from a checkout ("" when unknown), and the
    sweep the run is a point of ("" for none)."""

    dut: str = ""
    operator: str = ""
    station: str = ""
    host: str = ""
    git_commit: str = ""
    sweep: str = ""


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
    metadata: RunMetadata = field(default_factory=RunMetadata)
    outcome: Outcome = Outcome.RUNNING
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
    trace_alignment: dict[str, object] = field(default_factory=dict)
    """How trace.asc lines up with signals.parquet (see bench.trace.alignment)."""
    sim_truth: object = None

    @property
    def finished(self) -> bool:
        """True once the outcome is PASS, FAIL or ABORTED."""
        return self.outcome in (Outcome.PASS, Outcome.FAIL, Outcome.ABORTED)

    def limited(self) -> list[MeasurementResult]:
        """The measurements that have limits (those `N/M in limits` counts)."""
        return [m for m in self.measurements.values() if m.has_limits]

    def finish(self, declared: tuple[Measurement, ...], aborted: str | None) -> Outcome:
        """Set the outcome: ABORTED with the reason; FAIL if a check failed, a limit failed,
        or a measurement was not measured (with its reason) or never taken."""
        missing = [m.name for m in declared
                   if m.name not in self.measurements and m.name not in self.not_measured]
        failed = [name for name, m in self.measurements.items() if m.passed is False]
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

    @classmethod
    def from_json(cls, text: str) -> RunRecord:
        """The record results.json `text` holds (for reports, the index and comparisons)."""
        data = json.loads(text)
        known = {f.name for f in dataclasses.fields(cls)}
        values = {key: value for key, value in data.items() if key in known}
        values["metadata"] = RunMetadata(**{k: v for k, v in data.get("metadata", {}).items()
                                            if k in {f.name for f in
                                                     dataclasses.fields(RunMetadata)}})
        values["outcome"] = Outcome(data.get("outcome") or Outcome.INCOMPLETE)
        values["measurements"] = {name: MeasurementResult.from_json(m)
                                  for name, m in data.get("measurements", {}).items()}
        values["not_measured"] = {name: NotMeasured(m.get("unit", ""), m.get("low"),
                                                    m.get("high"), m.get("reason", ""))
                                  for name, m in data.get("not_measured", {}).items()}
        return cls(**values)
