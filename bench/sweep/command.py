"""`bench sweep`: run a sweep's points on Dask, then write sweep.parquet and its report.

A sweep lives in OUT/sweeps/ID/: sweep.json (the design, the config file's digest),
points.jsonl (every finished point, as it finished), sweep.parquet and report.html/.pdf.
Its runs are ordinary run folders in OUT, each with `[run] sweep = ID` in its config, its
results' metadata and the index (`bench runs --sweep ID`). The id is derived from the design
and the config file's content unless `--id` names it, so the same command finds its sweep
again and runs only the points it lacks.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import signal
import time
from collections import Counter
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass, replace
from datetime import UTC, datetime
from pathlib import Path
from typing import TextIO

from bench.archive import archive_location
from bench.config import ConfigError
from bench.run_folder import write_atomic
from bench.signal_handlers import signals_handled
from bench.sweep.coverage import coverage
from bench.sweep.design import Point, SweepDesign
from bench.sweep.engine import PointResult, finished_points, run_points
from bench.sweep.report import render_page, write_report
from bench.sweep.table import SweepRow, sweep_rows, write_table
from bench.tomlwrite import literal
from procedures.registry import get_procedure
from protocols.errors import EXIT_ABORTED, EXIT_FAIL, EXIT_PASS, BadInputError

SWEEPS_DIR = "sweeps"
LOCK_FILE = "running.lock"
DESIGN_FILE = "sweep.json"
TABLE_FILE = "sweep.parquet"


class SweepBusyError(BadInputError):
    """The sweep is being run by another process."""


@dataclass(frozen=True)
class SweepRequest:
    """What `bench sweep` was asked to do."""

    design: SweepDesign
    config_file: Path | None = None
    out_dir: Path = Path("runs")
    sweep_id: str | None = None
    workers: int | None = None
    """Worker processes of the LocalCluster (None: one per core)."""
    scheduler: str | None = None
    """An existing cluster's scheduler (tcp://HOST:PORT) instead of a LocalCluster."""
    index: str | None = None
    """Where the runs are indexed (None: OUT/index.sqlite)."""
    command: str = ""
    """The command line, for the report."""
    point_reports: bool = False
    """Render every point's report.html/.pdf (slow; `bench report RUN` does it later)."""


@dataclass(frozen=True)
class SweepOutcome:
    """What a sweep left: its folder, its rows, and the exit code it maps to."""

    sweep_id: str
    folder: Path
    rows: list[SweepRow]
    total: int
    exit_code: int
    interrupted: bool = False


def _config_digest(config_file: Path | None) -> str:
    if config_file is None:
        return ""
    try:
        return hashlib.sha256(config_file.read_bytes()).hexdigest()
    except OSError as error:
        raise ConfigError(f"config file '{config_file}': {error.strerror}") from None


def _design_document(design: SweepDesign) -> dict[str, object]:
    document = asdict(design)
    document["grid"] = {k: list(v) for k, v in design.grid.items()}
    document["sample"] = {k: f"{d.kind}({d.a}, {d.b})" for k, d in design.sample.items()}
    return document


def default_sweep_id(design: SweepDesign, config_digest: str) -> str:
    """PROCEDURE-DIGEST: the same design and config file give the same id."""
    text = json.dumps([_design_document(design), config_digest], sort_keys=True, default=str)
    return f"{design.procedure}-{hashlib.sha256(text.encode()).hexdigest()[:10]}"


def _check_id(sweep_id: str) -> str:
    if not sweep_id or "/" in sweep_id or sweep_id.startswith(".") or sweep_id != sweep_id.strip():
        raise ConfigError(f"--id {sweep_id!r}: a sweep id is a plain folder name")
    return sweep_id


def _claim_folder(folder: Path, request: SweepRequest, digest: str) -> None:
    """Write sweep.json, or check that the sweep found there used the same config file."""
    path = folder / DESIGN_FILE
    if path.exists():
        earlier = json.loads(path.read_text(encoding="utf-8"))
        if earlier.get("config_sha256", "") != digest:
            raise ConfigError(f"sweep {folder.name} was run with another config file "
                              f"({earlier.get('config_file') or 'none'}); give another --id")
        if earlier.get("procedure") != request.design.procedure:
            raise ConfigError(f"sweep {folder.name} is a sweep of {earlier.get('procedure')}, "
                              f"not {request.design.procedure}; give another --id")
    write_atomic(path, json.dumps({
        "sweep_id": folder.name, "procedure": request.design.procedure,
        "design": _design_document(request.design),
        "config_file": None if request.config_file is None else str(request.config_file),
        "config_sha256": digest, "command": request.command,
        "written_utc": datetime.now(UTC).isoformat()}, indent=2, default=str) + "\n")


class _Progress:
    """One line per finished point: count, outcome, parameters, run or error, ETA."""

    def __init__(self, stdout: TextIO, already: int) -> None:
        self.stdout = stdout
        self.started = time.monotonic()
        self.already = already
        self.lost = 0

    def __call__(self, done: int, total: int, result: PointResult, kept: bool) -> None:
        elapsed = time.monotonic() - self.started
        ran = done - self.already
        if not kept:
            self.lost += 1
        remaining = total - done
        eta = f", ETA {elapsed / ran * remaining:.0f} s" if ran > 0 and remaining else ""
        outcome = ("NOT RUN" if not kept else
                   "ERROR" if result.results is None else str(result.results.get("outcome")))
        where = Path(result.folder).name if result.folder else (result.error or "")
        parameters = " ".join(f"{k}={literal(v)}" for k, v in result.parameters.items())
        print(f"[{done}/{total}] {outcome} seed={result.seed} {parameters} {where} "
              f"({elapsed:.0f} s{eta})".replace("  ", " "), file=self.stdout, flush=True)


@contextmanager
def _sweep_lock(folder: Path) -> Iterator[None]:
    """Hold the sweep's lock: one process runs a sweep at a time."""
    handle = (folder / LOCK_FILE).open("a+", encoding="utf-8")
    try:
        try:
            fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.seek(0)
            holder = handle.read().strip() or "?"
            raise SweepBusyError(f"sweep {folder.name} is being run by another process "
                                 f"(pid {holder}); wait for it or stop it first") from None
        handle.truncate(0)
        handle.write(f"{os.getpid()}\n")
        handle.flush()
        yield
    finally:
        handle.close()


def _raise_interrupt(_signum: int, _frame: object) -> None:
    """SIGTERM ends the sweep as Ctrl-C does (finished points kept, cluster shut down)."""
    raise KeyboardInterrupt("SIGTERM")


def _check_shared_config(request: SweepRequest) -> None:
    """The procedure, the config file and the shared `--set`s, validated before any cluster
    starts (a bad value in one point's grid or draw fails that point only)."""
    from bench.session import load_config

    entry = get_procedure(request.design.procedure)
    load_config(entry.default_bench, request.config_file, request.design.sets, None,
                entry.load().parameters)


def run_sweep(request: SweepRequest, stdout: TextIO) -> SweepOutcome:
    """Run the sweep's missing points, then write its table and report (see the module)."""
    design = request.design
    _check_shared_config(request)
    points = design.points()
    digest = _config_digest(request.config_file)
    sweep_id = _check_id(request.sweep_id or default_sweep_id(design, digest))
    if request.index is None and archive_location(request.out_dir).kind == "postgresql":
        # the station's archive, named to the workers (they may have no user config)
        request = replace(request, index=archive_location(request.out_dir).target)
    elif request.index is not None:
        archive_location(request.out_dir, request.index)  # a bad location: refused here
    folder = request.out_dir / SWEEPS_DIR / sweep_id
    folder.mkdir(parents=True, exist_ok=True)
    with _sweep_lock(folder):
        _claim_folder(folder, request, digest)
        return _run_claimed(request, sweep_id, folder, points, stdout)


def _run_claimed(request: SweepRequest, sweep_id: str, folder: Path, points: list[Point],
                 stdout: TextIO) -> SweepOutcome:
    design = request.design
    already = len({p.key for p in points} & set(finished_points(folder)))
    print(f"sweep {sweep_id}: {len(points)} point(s) of {design.procedure}, {already} done "
          f"already; folder {folder.resolve()}", file=stdout, flush=True)
    progress = _Progress(stdout, already)
    interrupted = False
    results: dict[str, PointResult] = {}
    try:
        with signals_handled(_raise_interrupt, signal.SIGTERM):
            results = run_points(design, folder, out_dir=request.out_dir, sweep_id=sweep_id,
                                 config_file=request.config_file, workers=request.workers,
                                 scheduler=request.scheduler, progress=progress,
                                 index=request.index, render_reports=request.point_reports)
    except KeyboardInterrupt:
        interrupted = True
        results = {p.key: r for p in points
                   if (r := finished_points(folder).get(p.key)) is not None}
    rows = sweep_rows(points, results)
    keys = list(dict.fromkeys(k for p in points for k in p.parameters))
    write_table(folder / TABLE_FILE, rows, keys, sweep_id=sweep_id, procedure=design.procedure)
    if not interrupted:
        summary = _summary(request, sweep_id, len(points), len(rows))
        page = render_page(sweep_id=sweep_id, procedure=design.procedure, summary=summary,
                           rows=rows, parameter_keys=keys, found=coverage(rows))
        write_report(folder, page)
    return SweepOutcome(sweep_id, folder.resolve(), rows, len(points),
                        _exit_code(rows, len(points), interrupted or progress.lost > 0),
                        interrupted)


def _summary(request: SweepRequest, sweep_id: str, total: int, done: int
             ) -> list[tuple[str, object]]:
    design = request.design
    return [("sweep id", sweep_id), ("procedure", design.procedure),
            ("points", f"{done} of {total} finished"),
            ("shared --set", " ".join(design.sets) or "—"),
            ("grid", "; ".join(f"{k} = {', '.join(literal(v) for v in vs)}"
                               for k, vs in design.grid.items()) or "—"),
            ("sampled", "; ".join(f"{k} ~ {d.kind}({d.a:g}, {d.b:g})"
                                  for k, d in design.sample.items())
             + (f" ({design.samples} samples, design seed {design.design_seed})"
                if design.sample else "") or "—"),
            ("seeds", f"0 .. {design.seeds - 1}"),
            ("config file", str(request.config_file) if request.config_file else "—"),
            ("command", request.command or "—")]


def _exit_code(rows: list[SweepRow], total: int, incomplete: bool) -> int:
    """0 when every point passed, 1 when some failed a limit, 3 when a point aborted, left
    no run, or the sweep did not finish (interrupted, a point not run)."""
    outcomes = Counter(r.outcome for r in rows)
    if incomplete or len(rows) < total or outcomes.keys() - {"PASS", "FAIL"}:
        return EXIT_ABORTED
    return EXIT_FAIL if outcomes["FAIL"] else EXIT_PASS


def outcome_line(outcome: SweepOutcome) -> str:
    """The closing line: how the points ended, and where the table and report are."""
    counts = Counter(r.outcome for r in outcome.rows)
    text = ", ".join(f"{n} {o}" for o, n in sorted(counts.items())) or "no point finished"
    if outcome.interrupted:
        return (f"sweep {outcome.sweep_id} interrupted: {len(outcome.rows)} of "
                f"{outcome.total} points done ({text}); the same command runs the rest. "
                f"{outcome.folder / TABLE_FILE}")
    return (f"sweep {outcome.sweep_id}: {len(outcome.rows)} of {outcome.total} points ({text})"
            f"\n{outcome.folder / TABLE_FILE}\n{outcome.folder / 'report.html'}")
