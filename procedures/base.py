"""What a procedure is: parameters, declared measurements, steps and a guaranteed teardown.

A procedure is a plain object. The runtime validates its parameters from [procedure], calls
`prepare(params, dut)` before the bus (bad input is refused there), `run(ctx)` and then,
whatever happened, `teardown(ctx)`. It sees the bench only through the
RunContext: drivers by node name, the cycle clock, the signal recorder, prompts, measurements.
It never sees a plant: the runtime adds a simulated plant's truth to the results itself.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Protocol, TypeVar

from pydantic import BaseModel, ConfigDict

from drivers.drive_config import ALL_FEEDBACK, Feedback
from drivers.interfaces import Drive, Driver
from drivers.safe_stop import stop_drives
from drivers.tracker import Tracker
from procedures.reporting import ReportSection
from protocols.errors import RunAbortedError


class ProcedureAbortError(RunAbortedError):
    """A procedure cannot go on safely (a node it needs is missing, a cable went slack, the
    tracker lost the marker): the run ends ABORTED with this one-line reason."""


class NodeRole(enum.StrEnum):
    """What a procedure needs a node for; each node kind of a bench fills some roles."""

    DRIVE = "drive"
    SLIDER = "slider axis"
    ENCODER = "encoder"
    FORCE_SENSOR = "force sensor"
    TRACKER = "motion-capture tracker"


class ProcedureParameters(BaseModel):
    """Base of every procedure's parameter model: unknown keys are errors, numbers finite."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


@dataclass(frozen=True)
class Measurement:
    """A declared measurement: name (with its unit suffix), unit, optional limits (inclusive)."""

    name: str
    unit: str
    low: float | None = None
    high: float | None = None
    description: str = ""

    def passed(self, value: float) -> bool:
        """True when `value` is finite and inside the limits that are set."""
        return (math.isfinite(value) and (self.low is None or value >= self.low)
                and (self.high is None or value <= self.high))


class RunContext(Protocol):
    """What the runtime hands a procedure (see bench.context.BenchContext)."""

    params: Any
    """The procedure's validated parameter model."""
    dut: Any
    """The device under test as its description gives it ([dut], validated by the bench's
    model): what the procedure may assume before it measures; the device may differ."""
    nodes: Mapping[str, Driver | Tracker]
    """Every driver of the bench by node name (Epos4Drive, SliderAxis, Encoder, ...), and
    sources that are no CAN node (a tracker)."""
    drives: Mapping[str, Drive]
    """The motion drives among `nodes` (those with CiA 402 and cyclic set-points)."""

    @property
    def time_s(self) -> float:
        """Bench time (s): simulated seconds in lock-step, nominal SYNC time in real time."""
        ...

    @property
    def cycle_period_s(self) -> float:
        """Communication cycle period (s)."""
        ...

    def cycle(self) -> None:
        """Send every drive's RPDOs, send SYNC, wait for this cycle's TPDOs."""
        ...

    def record(self, **signals: float | bool | str) -> None:
        """Record one row of signals at the current bench time: numbers in SI with the unit
        in the name, flags as bool, states (phases) as str."""
        ...

    def progress(self, fraction: float, step: str) -> None:
        """Report progress (0..1) and the current step on the operator's terminal."""
        ...

    def prompt(self, action: str, message: str, hold: Callable[[], object] | None = None
               ) -> str:
        """Ask the operator for `action` (e.g. "clamp_output", shown as the sentence
        `message`); returns the acknowledgement. While a person acts, `hold` runs every
        cycle period: one cycle of the procedure's own control that keeps the drives where
        they are (None: `cycle`, which repeats the set-points in force - right for drives
        that hold their position themselves, CSP or PPM, or disabled ones)."""
        ...

    def measure(self, name: str, value: float,
                interval: tuple[float, float] | None = None, *,
                limits: tuple[float | None, float | None] | None = None) -> bool:
        """Take the declared measurement `name`, with its 95 % interval (low, high) in the
        measurement's unit when the analysis estimated one, judged by `limits` (low, high)
        where they depend on the device (worked out by the procedure), else by the declared
        ones; returns False only when a limit is set and not met."""
        ...

    def fit(self, name: str, result: object) -> None:
        """Store a fit result (a dataclass or mapping with value and uncertainty)."""
        ...

    def not_measured(self, name: str, reason: str) -> None:
        """Declare that measurement `name` could not be taken, and why (one sentence): the
        run fails, saying so, which is not a limit failure."""
        ...

    def fail(self, reason: str) -> None:
        """Fail the run for `reason` (one sentence naming an inconsistency: two estimates
        that disagree, a device that differs from its description); measurements stay."""
        ...

    def output_path(self, filename: str) -> Path:
        """Where to write the procedure's own data file `filename` (in the run folder)."""
        ...


NodeT = TypeVar("NodeT")


def require_node(ctx: RunContext, name: str, kind: type[NodeT], what: str) -> NodeT:
    """The driver of node `name` as a `kind`; ProcedureAbortError naming `what` when the
    bench has no such node, or one of another kind."""
    node = ctx.nodes.get(name)
    if node is None:
        raise ProcedureAbortError(f"no {what}: this procedure needs node '{name}', which the "
                                  f"bench does not provide")
    if not isinstance(node, kind):
        raise ProcedureAbortError(f"node '{name}' is no {what} ({type(node).__name__})")
    return node


class Procedure:
    """Base of every procedure. Subclasses set the class attributes and implement `run`; its
    name, default bench and description are its entry in procedures.registry."""

    parameters: ClassVar[type[ProcedureParameters]] = ProcedureParameters
    measurements: ClassVar[tuple[Measurement, ...]] = ()
    drive_feedback: ClassVar[frozenset[Feedback]] = ALL_FEEDBACK
    """The actual values the procedure reads from its drives besides statusword and position
    (velocity, torque): only these are mapped, so the bus keeps its headroom; a drive
    raises NotReceivedError for one that is not."""

    @classmethod
    def required_nodes(cls, params: Any) -> Mapping[str, NodeRole]:
        """The nodes the procedure needs with `params`, by node name; the runtime refuses a
        bench without them before a run starts (none by default)."""
        return {}

    def prepare(self, params: Any, dut: Any) -> None:
        """Work out what can be before the bus (a plan from `params` and the [dut]
        description); raise protocols.errors.BadInputError with a sentence when the run
        cannot be made, before any run folder exists (nothing by default)."""

    @classmethod
    def measurement(cls, name: str) -> Measurement:
        """The declaration of measurement `name`; KeyError names undeclared ones."""
        for declared in cls.measurements:
            if declared.name == name:
                return declared
        raise KeyError(f"{cls.__name__}: measurement {name!r} is not declared")

    def run(self, ctx: RunContext) -> None:
        """The procedure's steps."""
        raise NotImplementedError

    def report_sections(self) -> tuple[ReportSection, ...]:
        """The procedure's part of the run report (figures, tables), built from what `run`
        measured; called after teardown, also for an aborted run (with what it has)."""
        return ()

    def teardown(self, ctx: RunContext) -> None:
        """Leave every drive safe whatever happened: all quick-stopped together, the clock
        cycling so a lock-step plant runs on while they ramp down, then disabled
        (drivers.safe_stop.stop_drives, which never raises)."""
        stop_drives(ctx.drives.values(), ctx.cycle)
