"""Wiring of a run: config -> bus -> (in-process simulated bench) -> drivers -> clock ->
procedure -> run folder and index; and of `bench sim`, which only serves a bench's devices.

Without a bus spec, the procedure's bench is simulated in this process on a fresh direct
channel (bench.direct_bus), and the master network pumps it (idle = sim.poll): one thread,
lock-step, reproducible. With a spec, the devices are whatever answers on that bus.

What a run writes, in order: config.toml and a RUNNING results.json before the first frame
(replaced atomically at every measurement and at the end); signals, trace and log as they
arrive; when the procedure has ended, results.json first, then the report and the index row,
each on its own, so a failure (or Ctrl-C) in one of them is logged and loses nothing else.
"""

from __future__ import annotations

import logging
import signal
import socket
import subprocess
import threading
import uuid
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, replace
from datetime import UTC, datetime
from importlib import import_module
from importlib.metadata import version
from pathlib import Path
from typing import Any, TextIO

import can

from bench import index
from bench.archive import archive_location
from bench.benches.registry import BenchDefinition, Simulation, get_bench
from bench.busspec import close_bus, open_bus, parse_bus_spec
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
from bench.interrupts import interrupts_raise, signals_deferred
from bench.limits import AppliedLimit, applied_limits
from bench.node_kinds import NODE_MODELS, build_nodes, check_required_nodes
from bench.operator import SimulatedOperator, TerminalOperator
from bench.progress import ProgressBar
from bench.report import write_reports
from bench.run_folder import DiskFullError, RunFolder, is_disk_full, write_atomic
from bench.run_record import RunMetadata, RunRecord
from bench.signal_recorder import SignalRecorder
from bench.tomlwrite import quote
from bench.trace import TraceWriter, alignment
from bench.vendor_files import write_vendor_files
from drivers.network import MasterNetwork
from procedures.base import Procedure
from procedures.registry import get_procedure
from protocols.errors import StiffBenchError

log = logging.getLogger(__name__)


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
    dut: str | None = None
    operator: str | None = None
    view: str | None = None
    """Stream to a rerun viewer: "spawn" or its gRPC URL; None for none."""
    index: str | None = None
    """Where the run is indexed (`--index`, see bench.archive); None: the user config's
    [archive], else OUT/index.sqlite."""
    render_reports: bool = True
    """Render report.html and report.pdf at the end; a sweep's points keep only the report's
    sections (`bench report RUN` renders them)."""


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
    """A bench simulated in this process on its own direct channel (bench.direct_bus)."""

    channel: str
    """Bus spec of the channel the master joins."""
    bus: can.BusABC
    simulation: Simulation


def simulate(definition: BenchDefinition, config: RunConfig, realtime: bool
             ) -> InProcessSimulation:
    """Build the bench's simulation on a fresh direct channel (bench.direct_bus); a config the
    simulated hardware cannot serve raises ConfigError before any run folder exists."""
    channel = f"direct:stiffbench-{uuid.uuid4().hex[:12]}"
    bus = open_bus(channel, config.bench.bitrate)
    try:
        simulation = definition.build_sim(bus, simulated_hardware(definition, config), realtime)
    except BaseException:
        close_bus(bus)
        raise
    return InProcessSimulation(channel, bus, simulation)


LAZY_ANALYSIS_MODULES = ("scipy.special", "scipy.optimize", "scipy.integrate")
"""What the models and procedures import inside their functions (so that `bench show` and
`bench list` answer at once) and a run may need between two cycles."""


def load_analysis() -> None:
    """Import LAZY_ANALYSIS_MODULES (1-2 s on a busy machine) before the drives are enabled.
    Imported mid-run, between two cycles, they would stall the cycle with the drives under
    torque until every drive's heartbeat consumer stops it."""
    for name in LAZY_ANALYSIS_MODULES:
        import_module(name)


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


def _abort_reason(error: BaseException, folder: Path) -> str:
    if isinstance(error, KeyboardInterrupt):
        return f"interrupted ({error.args[0] if error.args else 'Ctrl-C'})"
    if isinstance(error, OSError) and is_disk_full(error):
        return str(DiskFullError.of(error, folder))
    if isinstance(error, StiffBenchError):
        return str(error)
    log.exception("internal error")
    return f"internal error: {type(error).__name__}: {error}"


def git_commit() -> str:
    """The project's git commit when it runs from a checkout, else ""."""
    root = Path(__file__).resolve().parents[1]
    if not (root / ".git").exists():
        return ""
    try:
        done = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                              text=True, timeout=5, check=False)
    except (OSError, subprocess.SubprocessError):
        return ""
    return done.stdout.strip() if done.returncode == 0 else ""


def _metadata(config: RunConfig) -> RunMetadata:
    return RunMetadata(dut=config.run.dut, operator=config.run.operator,
                       station=config.run.station, host=socket.gethostname(),
                       git_commit=git_commit(), sweep=config.run.sweep)


def _metadata_sets(request: RunRequest) -> tuple[str, ...]:
    """--dut and --operator as the [run] keys they set."""
    sets = []
    if request.dut is not None:
        sets.append(f"run.dut={quote(request.dut)}")
    if request.operator is not None:
        sets.append(f"run.operator={quote(request.operator)}")
    return tuple(sets)


def run_procedure(request: RunRequest, *, stdin: TextIO, stderr: TextIO,
                  stdout: TextIO | None = None) -> tuple[RunRecord, RunFolder]:
    """Run one procedure end to end; bad input raises, everything after lands in the folder.

    Progress lines (when stderr is no terminal) go to `stdout`; warnings (bus load, an
    output that could not be written) to `stderr`. DiskFullError when not even the run's
    record could be written.
    """
    entry = get_procedure(request.procedure)
    procedure_cls = entry.load()
    definition, config = load_config(entry.default_bench, request.config_file,
                                     (*request.sets, *_metadata_sets(request)), request.seed,
                                     procedure_cls.parameters)
    limits = applied_limits(config.limits, entry.name, procedure_cls.measurements,
                            config.run.dut)
    bus_spec = request.bus if request.bus is not None else config.bench.bus
    if bus_spec is not None:
        parse_bus_spec(bus_spec)
    archive_location(request.out_dir, request.index)  # a bad location: refused here
    check_required_nodes(entry.name, procedure_cls.required_nodes(config.procedure), config,
                         bench=definition.name,
                         served=definition.served_roles if bus_spec is None else {})
    procedure = procedure_cls()
    procedure.prepare(config.procedure, config.dut)  # e.g. a plan: refused before the bus
    simulation = None if bus_spec is not None else simulate(definition, config, request.realtime)
    started = datetime.now(UTC)
    try:
        folder = RunFolder.create(request.out_dir, entry.name, started.astimezone())
    except BaseException as error:
        if simulation is not None:
            close_bus(simulation.bus)
        if isinstance(error, OSError) and is_disk_full(error):
            raise DiskFullError.of(error, request.out_dir) from None
        raise
    record = RunRecord(run_id=folder.run_id, procedure=entry.name,
                       bench=definition.name, started_utc=started.isoformat(),
                       seed=config.sim.seed, simulated=bus_spec is None,
                       software_version=version("stiffbench"), bus=bus_spec or "in-process",
                       clock="realtime" if request.realtime else "lockstep",
                       metadata=_metadata(config))
    record.trace_alignment = alignment(config.bench.cycle_period_s, record.clock)
    writer = _RecordWriter(folder, record)
    lock = folder.hold_lock()
    try:
        writer.start(config)
        index.try_add_run(request.out_dir, record, folder.path, stderr, request.index)
        with run_log(folder.log), interrupts_raise():
            log.info("run %s: %s on %s (%s, %s), DUT %r, operator %r", record.run_id,
                     entry.name, definition.name, record.bus, record.clock,
                     record.metadata.dut, record.metadata.operator)
            _Run(procedure, config, folder, record, limits, writer, simulation).execute(
                bus_spec, request, stdin, stderr, stdout)
            with signals_deferred("writing the run's outputs", deliver=False):
                writer.finish()
                _side_outputs(folder, record, procedure, request, stderr)
    finally:
        folder.release_lock(lock)
    return record, folder


class _RecordWriter:
    """Keeps results.json in step with the record: RUNNING at the start, after every
    measurement and fit, and the outcome at the end (each time an atomic replace)."""

    def __init__(self, folder: RunFolder, record: RunRecord) -> None:
        self.folder = folder
        self.record = record
        self.failed: BaseException | None = None

    def start(self, config: RunConfig) -> None:
        """The effective config and the RUNNING record."""
        try:
            write_atomic(self.folder.config, config.to_toml())
            write_atomic(self.folder.results, self.record.to_json())
        except OSError as error:
            if is_disk_full(error):
                raise DiskFullError.of(error, self.folder.path) from None
            raise

    def update(self) -> None:
        """The record so far (a failure is kept for the end: the run itself goes on)."""
        try:
            write_atomic(self.folder.results, self.record.to_json())
        except OSError as error:
            if self.failed is None:
                log.error("results.json could not be updated: %s", error)
            self.failed = error

    def finish(self) -> None:
        """The finished record; DiskFullError (naming the folder) when the disk is full."""
        try:
            write_atomic(self.folder.results, self.record.to_json())
        except OSError as error:
            log.error("results.json could not be written: %s", error)
            if is_disk_full(error):
                raise DiskFullError.of(error, self.folder.path) from None
            raise


def _side_outputs(folder: RunFolder, record: RunRecord, procedure: Procedure,
                  request: RunRequest, stderr: TextIO) -> None:
    """Report and index after results.json, each on its own: a failure is logged and said
    on stderr, never losing the record."""
    try:
        write_reports(folder, record, procedure.report_sections, request.render_reports)
    except Exception as error:  # the results are on disk; `bench report` rebuilds the page
        log.exception("report of %s failed", record.run_id)
        print(f"bench: warning: report not written ({type(error).__name__}: {error}); "
              f"`bench report {folder.path}` rebuilds it", file=stderr)
    index.try_add_run(request.out_dir, record, folder.path, stderr, request.index)


class _Run:
    """One run between its folder's creation and its results: everything it opens is closed
    and every way out (limits, faults, Ctrl-C, bugs) ends in the run record."""

    def __init__(self, procedure: Procedure, config: RunConfig, folder: RunFolder,
                 record: RunRecord, limits: dict[str, AppliedLimit], writer: _RecordWriter,
                 simulation: InProcessSimulation | None) -> None:
        self.procedure = procedure
        self.config = config
        self.record = record
        self.folder = folder
        self.limits = limits
        self.writer = writer
        self.simulation = simulation
        self.sim = None if simulation is None else simulation.simulation.bench
        self.trace = TraceWriter(folder.trace)
        self.recorder: SignalRecorder | None = None
        self.clock: Clock | None = None
        self.buses: list[can.BusABC] = [] if simulation is None else [simulation.bus]

    def execute(self, bus_spec: str | None, request: RunRequest, stdin: TextIO,
                stderr: TextIO, stdout: TextIO | None) -> None:
        """Run the procedure and fill in the record's outcome and statistics."""
        aborted: str | None = None
        try:
            self.recorder = SignalRecorder(
                self.folder.signals, self.folder.recording, self.folder.run_id,
                stream_path=self.folder.signal_stream, devices=tuple(self.config.nodes),
                on_flush=self._flushed, view=request.view)
            self._run(bus_spec, request.realtime, stdin, stderr, stdout)
        except BaseException as error:  # every way out of a run ends in its folder
            aborted = _abort_reason(error, self.folder.path)
        finally:
            with signals_deferred("closing the run", deliver=False):  # nor the record
                self._finish(aborted)

    def _finish(self, aborted: str | None) -> None:
        """Buses closed, statistics and truth taken, outcome set, files closed."""
        self._shut_down()
        self.record.finish(self.procedure.measurements, aborted)
        if self.recorder is not None and self.clock is not None:
            self.recorder.event(self.clock.time_s, self.clock.count,
                                f"outcome {self.record.outcome} {self.record.reason}".rstrip())
        problem = self._close_files()
        if problem is not None and aborted is None:
            self.record.finish(self.procedure.measurements, problem)
        log.info("outcome %s %s", self.record.outcome, self.record.reason)

    def _flushed(self) -> None:
        self.trace.flush()
        for handler in logging.getLogger().handlers:
            handler.flush()

    def _open_bus(self, spec: str) -> can.BusABC:
        self.buses.append(open_bus(spec, self.config.bench.bitrate))
        return self.buses[-1]

    def _run(self, bus_spec: str | None, realtime: bool, stdin: TextIO, stderr: TextIO,
             stdout: TextIO | None) -> None:
        """Open the bus, bring up the nodes, run the procedure and its teardown."""
        config, bench = self.config, self.config.bench
        assert self.recorder is not None
        load_analysis()
        if self.simulation is not None:  # the simulated bench in this process, pumped by us
            bus_spec = self.simulation.channel
        assert bus_spec is not None
        network = MasterNetwork(self._open_bus(bus_spec), on_frame=self.trace.on_frame,
                                on_data_frame=self.trace.on_data_frame,
                                idle=None if self.sim is None else self.sim.poll,
                                name=self.record.bus,
                                idle_settles=self.sim is not None and not realtime)
        nodes = build_nodes(network, config, type(self.procedure).drive_feedback)
        self.record.bus_load = nodes.check_bus_load(bench.cycle_period_s, bench.bitrate, stderr)
        clock_type = RealtimeClock if realtime else LockstepClock
        self.clock = clock_type(network, bench.cycle_period_s, tuple(nodes.drivers.values()))
        network.produce_heartbeat(bench.master_node_id, bench.master_heartbeat_period_s)
        nodes.configure()
        _guarded("vendor files", lambda: write_vendor_files(self.folder, config, nodes.drivers))
        operator = (TerminalOperator(stdin, stderr, bench.prompt_timeout_s) if self.sim is None
                    else SimulatedOperator(self.sim.plant))
        progress_bar = ProgressBar(stderr, self.record.procedure, stdout)
        served = {} if self.simulation is None else self.simulation.simulation.served
        ctx = BenchContext(params=config.procedure, nodes={**served, **nodes.drivers},
                           drives=nodes.drives, clock=self.clock, recorder=self.recorder,
                           record=self.record, progress_bar=progress_bar, operator=operator,
                           folder=self.folder.path, limits=self.limits,
                           on_change=self.writer.update, dut=config.dut)
        try:
            self.procedure.run(ctx)
        except BaseException:
            with signals_deferred("tearing down", deliver=False):  # the run is ending anyway
                self._teardown(ctx, reraise=False)  # the run's own error is the reason
            raise
        else:
            with signals_deferred("tearing down"):  # then delivered: the run ends ABORTED
                self._teardown(ctx, reraise=True)
        finally:
            progress_bar.close()

    def _teardown(self, ctx: BenchContext, reraise: bool) -> None:
        """The procedure's teardown; signals are deferred around it (the drives first)."""
        try:
            self.procedure.teardown(ctx)
        except Exception:
            log.exception("teardown of %s failed", self.record.procedure)
            if reraise:
                raise

    def _shut_down(self) -> None:
        """Close the buses; take the statistics and the simulated plant's truth."""
        for bus in reversed(self.buses):
            close_bus(bus)
        record = self.record
        record.frames = self.trace.frames
        if self.clock is not None:
            self.clock.close()
            record.cycle_stats = self.clock.stats()
        if self.sim is not None:
            try:
                record.sim_truth = self.sim.plant.truth()
            except Exception:
                log.exception("the simulated plant's truth could not be taken")
        record.finished_utc = datetime.now(UTC).isoformat()

    def _close_files(self) -> str | None:
        """Close signals and trace; an abort reason when the disk was full."""
        problem: str | None = None
        closes = [("trace", self.trace.close)]
        if self.recorder is not None:
            closes.insert(0, ("signals", self.recorder.close))
        for name, close in closes:
            try:
                close()
            except Exception as error:
                log.exception("closing the %s failed", name)
                if isinstance(error, OSError) and is_disk_full(error) and problem is None:
                    problem = str(DiskFullError.of(error, self.folder.path))
        return problem


def _guarded(what: str, action: Callable[[], object]) -> None:
    """Run `action`; a failure is logged (the run goes on without that output)."""
    try:
        action()
    except Exception:
        log.exception("%s not written", what)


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
        close_bus(sim_bus)
