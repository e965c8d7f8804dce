"""Wiring of a run: config -> bus -> (in-process simulated bench) -> drivers -> clock ->
procedure -> run folder and index; and of `bench sim`, which only serves a bench's devices.

Without a bus spec, the procedure's bench is simulated in this process on a fresh python-can
`virtual` channel, and the master network pumps it (idle = sim.poll): one thread, lock-step,
reproducible. With a spec, the devices are whatever answers on that bus.
"""

from __future__ import annotations

import logging
import signal
import threading
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, replace
from datetime import UTC, datetime
from importlib.metadata import version
from pathlib import Path
from typing import Any, TextIO

import can

from bench import index
from bench.benches.registry import BenchDefinition, Simulation, get_bench
from bench.busspec import open_bus, parse_bus_spec
from bench.clock import Clock, LockstepClock, RealtimeClock
from bench.config import (
    OpenSection,
    RunConfig,
    bench_name,
    merge,
    read_toml,
    user_document,
    validate,
    validate_nodes,
)
from bench.context import BenchContext
from bench.node_kinds import NODE_MODELS, build_nodes, check_required_nodes
from bench.operator import SimulatedOperator, TerminalOperator
from bench.progress import ProgressBar
from bench.report import write_report
from bench.run_folder import RunFolder
from bench.run_record import RunRecord
from bench.signal_recorder import SignalRecorder
from bench.trace import TraceWriter
from drivers.network import MasterNetwork
from procedures.base import Procedure
from procedures.registry import get_procedure
from protocols.errors import StiffBenchError

log = logging.getLogger(__name__)

class Interrupted(KeyboardInterrupt):
    """Ctrl-C or SIGTERM while a run or `bench sim` was going."""


@dataclass(frozen=True)
class RunRequest:
    """What `bench run` was asked to do."""

    procedure: str
    config_file: Path | None = None
    sets: tuple[str, ...] = ()
    bus: str | None = None
    out_dir: Path = Path("runs")
    seed: int | None = None
    realtime: bool = False


def load_config(default_bench: str, config_file: Path | None, sets: tuple[str, ...],
                seed: int | None, procedure_model: type[Any]) -> tuple[BenchDefinition,
                                                                       RunConfig]:
    """The bench and its validated config: bench default <- user file <- --set <- --seed."""
    user = user_document(config_file, (*sets, *(() if seed is None else (f"sim.seed={seed}",))))
    definition = get_bench(bench_name(user, default_bench))
    document = merge(read_toml(definition.default_config), user)
    config = validate(document, plant_model=definition.plant_model,
                      procedure_model=procedure_model, node_models=NODE_MODELS,
                      dut_model=definition.dut_model, plant_defaults=definition.plant_defaults)
    return definition, config


def simulated_hardware(definition: BenchDefinition, config: RunConfig) -> RunConfig:
    """The config a simulated bench is built from: the run's, with the bench's shipped nodes.

    The shipped [nodes] are the bench as built; a run's config may add nodes to it, but what
    it changes on a shipped node (node_id, od_file, encoder resolution) changes only what the
    master expects, so a wrong setting fails as it would on the real bench.
    """
    shipped = read_toml(definition.default_config).get("nodes", {})
    return replace(config, nodes={**config.nodes, **validate_nodes(shipped, NODE_MODELS)})


@dataclass(frozen=True)
class InProcessSimulation:
    """A bench simulated in this process on its own python-can virtual channel."""

    channel: str
    """Bus spec of the channel the master joins."""
    bus: can.BusABC
    simulation: Simulation


def simulate(definition: BenchDefinition, config: RunConfig, realtime: bool
             ) -> InProcessSimulation:
    """Build the bench's simulation on a fresh virtual channel; a config the simulated
    hardware cannot serve raises ConfigError before any run folder exists."""
    channel = f"virtual:stiffbench-{uuid.uuid4().hex[:12]}"
    bus = open_bus(channel, config.bench.bitrate)
    try:
        simulation = definition.build_sim(bus, simulated_hardware(definition, config), realtime)
    except BaseException:
        bus.shutdown()
        raise
    return InProcessSimulation(channel, bus, simulation)


@contextmanager
def interrupts_raise() -> Iterator[None]:
    """SIGTERM raises Interrupted like Ctrl-C does, for the duration of the block."""
    def handler(signum: int, _frame: object) -> None:
        raise Interrupted(signal.Signals(signum).name)
    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextmanager
def run_log(path: Path) -> Iterator[None]:
    """Send every log record of the process to the run's log file during the block."""
    handler = logging.FileHandler(path, encoding="utf-8")
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    root = logging.getLogger()
    previous_level = root.level
    root.addHandler(handler)
    root.setLevel(logging.INFO)
    try:
        yield
    finally:
        root.removeHandler(handler)
        root.setLevel(previous_level)
        handler.close()


def _abort_reason(error: BaseException) -> str:
    if isinstance(error, KeyboardInterrupt):
        return f"interrupted ({error.args[0] if error.args else 'Ctrl-C'})"
    if isinstance(error, StiffBenchError):
        return str(error)
    log.exception("internal error")
    return f"internal error: {type(error).__name__}: {error}"


def run_procedure(request: RunRequest, *, stdin: TextIO, stderr: TextIO
                  ) -> tuple[RunRecord, RunFolder]:
    """Run one procedure end to end; bad input raises, everything after lands in the folder."""
    entry = get_procedure(request.procedure)
    procedure_cls = entry.load()
    definition, config = load_config(entry.default_bench, request.config_file,
                                     request.sets, request.seed, procedure_cls.parameters)
    bus_spec = request.bus if request.bus is not None else config.bench.bus
    if bus_spec is not None:
        parse_bus_spec(bus_spec)
    check_required_nodes(entry.name, procedure_cls.required_nodes(config.procedure), config,
                         bench=definition.name,
                         served=definition.served_roles if bus_spec is None else {})
    procedure = procedure_cls()
    procedure.prepare(config.procedure, config.dut)  # e.g. a plan: refused before the bus
    simulation = None if bus_spec is not None else simulate(definition, config, request.realtime)
    started = datetime.now(UTC)
    try:
        folder = RunFolder.create(request.out_dir, entry.name, started.astimezone())
    except BaseException:
        if simulation is not None:
            simulation.bus.shutdown()
        raise
    folder.config.write_text(config.to_toml(), encoding="utf-8")
    record = RunRecord(run_id=folder.run_id, procedure=entry.name,
                       bench=definition.name, started_utc=started.isoformat(),
                       seed=config.sim.seed, simulated=bus_spec is None,
                       software_version=version("stiffbench"), bus=bus_spec or "in-process",
                       clock="realtime" if request.realtime else "lockstep")
    with run_log(folder.log), interrupts_raise():
        _Run(procedure, config, folder, record, simulation).execute(
            bus_spec, request.realtime, stdin, stderr)
    folder.results.write_text(record.to_json(), encoding="utf-8")
    write_report(folder.report, record, procedure)
    index.add_run(request.out_dir, record, folder.path)
    return record, folder


class _Run:
    """One run between its folder's creation and its results: everything it opens is closed
    and every way out (limits, faults, Ctrl-C, bugs) ends in the run record."""

    def __init__(self, procedure: Procedure, config: RunConfig, folder: RunFolder,
                 record: RunRecord, simulation: InProcessSimulation | None) -> None:
        self.procedure = procedure
        self.config = config
        self.record = record
        self.folder = folder
        self.simulation = simulation
        self.sim = None if simulation is None else simulation.simulation.bench
        self.clock: Clock | None = None
        self.buses: list[can.BusABC] = [] if simulation is None else [simulation.bus]
        self.trace = TraceWriter(folder.trace)
        self.recorder = SignalRecorder(folder.signals, folder.recording, folder.run_id,
                                       on_flush=self.trace.flush)

    def execute(self, bus_spec: str | None, realtime: bool, stdin: TextIO, stderr: TextIO
                ) -> None:
        """Run the procedure and fill in the record's outcome and statistics."""
        aborted: str | None = None
        try:
            self._run(bus_spec, realtime, stdin, stderr)
        except BaseException as error:  # every way out of a run ends in its folder
            aborted = _abort_reason(error)
        finally:
            self._close()
            self.record.finish(self.procedure.measurements, aborted)
            log.info("outcome %s %s", self.record.outcome, self.record.reason)

    def _open_bus(self, spec: str) -> can.BusABC:
        self.buses.append(open_bus(spec, self.config.bench.bitrate))
        return self.buses[-1]

    def _run(self, bus_spec: str | None, realtime: bool, stdin: TextIO, stderr: TextIO
             ) -> None:
        """Open the bus, bring up the nodes, run the procedure and its teardown."""
        config, bench = self.config, self.config.bench
        if self.simulation is not None:  # the simulated bench in this process, pumped by us
            bus_spec = self.simulation.channel
        assert bus_spec is not None
        network = MasterNetwork(self._open_bus(bus_spec), on_frame=self.trace.on_frame,
                                idle=None if self.sim is None else self.sim.poll)
        nodes = build_nodes(network, config)
        self.record.bus_load = nodes.check_bus_load(bench.cycle_period_s, bench.bitrate, stderr)
        clock_type = RealtimeClock if realtime else LockstepClock
        self.clock = clock_type(network, bench.cycle_period_s, tuple(nodes.drivers.values()))
        nodes.configure()
        operator = (TerminalOperator(stdin, stderr) if self.sim is None
                    else SimulatedOperator(self.sim.plant))
        progress_bar = ProgressBar(stderr, self.record.procedure)
        served = {} if self.simulation is None else self.simulation.simulation.served
        ctx = BenchContext(procedure=self.procedure, params=config.procedure, dut=config.dut,
                           nodes={**served, **nodes.drivers}, drives=nodes.drives,
                           clock=self.clock,
                           recorder=self.recorder, record=self.record,
                           progress_bar=progress_bar, operator=operator,
                           folder=self.folder.path)
        try:
            self.procedure.run(ctx)
        except BaseException:
            self._teardown(ctx, reraise=False)  # the run's own error is the reason
            raise
        else:
            self._teardown(ctx, reraise=True)
        finally:
            progress_bar.close()

    def _teardown(self, ctx: BenchContext, reraise: bool) -> None:
        try:
            self.procedure.teardown(ctx)
        except Exception:
            log.exception("teardown of %s failed", self.record.procedure)
            if reraise:
                raise

    def _close(self) -> None:
        """Close buses and files; take the statistics and the simulated plant's truth."""
        for bus in reversed(self.buses):
            bus.shutdown()
        self.recorder.close()
        self.trace.close()
        record = self.record
        record.frames = self.trace.frames
        if self.clock is not None:
            self.clock.close()
            record.cycle_stats = self.clock.stats()
        if self.sim is not None:
            record.sim_truth = self.sim.plant.truth()
        record.finished_utc = datetime.now(UTC).isoformat()


def serve_sim(bench: str, *, config_file: Path | None, sets: tuple[str, ...], bus: str,
              seed: int | None, realtime: bool, ready: TextIO) -> None:
    """`bench sim`: serve the bench's virtual devices on `bus` until Ctrl-C or SIGTERM."""
    definition, config = load_config(bench, config_file, (*sets, f"bench.name={bench}"), seed,
                                     OpenSection)
    sim_bus = open_bus(bus, config.bench.bitrate)
    stop = threading.Event()
    previous = {signum: signal.signal(signum, lambda *_: stop.set())
                for signum in (signal.SIGINT, signal.SIGTERM)}
    try:
        simulation = definition.build_sim(sim_bus, simulated_hardware(definition, config),
                                          realtime)
        clock = "real time" if realtime else "lock-step"
        print(f"bench sim {definition.name}: serving on {bus} ({clock}); Ctrl-C to stop",
              file=ready, flush=True)
        simulation.bench.serve(stop)
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        sim_bus.shutdown()
