"""Run a sweep's points on Dask distributed, keep each result as it arrives, resume.

Every point is an independent lock-step run (`bench.session.run_procedure`) in a worker
process: a `LocalCluster` with one single-threaded worker process per core by default, or
an existing cluster at `scheduler` (`tcp://HOST:PORT`; its workers need this package
installed: only the point's config travels, not code). A finished point is appended to the
sweep's `points.jsonl` at once (flushed and synced), so an interrupted sweep keeps every
finished point and a second run of the same sweep runs only the rest. A point that fails
(bad input, a bug) is recorded with its reason; the others go on.
"""

from __future__ import annotations

import io
import json
import logging
import os
import signal
import traceback
from collections.abc import Callable, Iterator
from contextlib import contextmanager, nullcontext
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

from bench.signal_handlers import signals_handled
from bench.sweep.design import Point, SweepDesign
from bench.tomlwrite import quote
from protocols.errors import BadInputError

log = logging.getLogger(__name__)

POINTS_FILE = "points.jsonl"
SCHEDULER_TIMEOUT_S = 10
"""How long connecting to an existing Dask scheduler may take (s)."""


class SchedulerUnavailableError(BadInputError):
    """`--scheduler` names no Dask scheduler that answers."""


@dataclass(frozen=True)
class PointJob:
    """What a worker needs to run one point (plain data: it travels to the worker)."""

    procedure: str
    config_file: str | None
    key: str
    sets: tuple[str, ...]
    seed: int
    parameters: dict[str, object]
    out_dir: str
    sweep_id: str
    index: str | None = None
    """Where the runs are indexed (see bench.archive); None: the user config's or OUT's."""
    render_reports: bool = False
    """Render each point's report.html and report.pdf (else `bench report RUN` does)."""

    def request_sets(self) -> tuple[str, ...]:
        """The point's `--set`s and the sweep id (`[run] sweep`, so it lands in config.toml,
        results.json and the index; it changes no measurement)."""
        return (*self.sets, f"run.sweep={quote(self.sweep_id)}")


@dataclass(frozen=True)
class PointResult:
    """One finished point: its run folder and results.json, or why it has none."""

    key: str
    seed: int
    parameters: dict[str, object]
    exit_code: int
    folder: str | None
    results: dict[str, Any] | None
    error: str | None = None


def run_point(job: PointJob) -> PointResult:
    """Run one point in this process (what a Dask worker calls)."""
    from bench.run_record import EXIT_CODES
    from bench.session import RunRequest, run_procedure
    from protocols.errors import StiffBenchError

    request = RunRequest(procedure=job.procedure, sets=job.request_sets(), seed=job.seed,
                         out_dir=Path(job.out_dir), index=job.index,
                         render_reports=job.render_reports,
                         config_file=None if job.config_file is None else Path(job.config_file))
    try:
        record, folder = run_procedure(request, stdin=io.StringIO(), stderr=io.StringIO())
    except StiffBenchError as error:
        return PointResult(job.key, job.seed, job.parameters, error.exit_code, None, None,
                           str(error))
    except Exception as error:  # a bug in one point must not stop the sweep
        return PointResult(job.key, job.seed, job.parameters, 3, None, None,
                           f"internal error: {type(error).__name__}: {error} "
                           f"({traceback.format_exc(limit=-1).strip().splitlines()[-1]})")
    results = json.loads((folder.path / "results.json").read_text(encoding="utf-8"))
    assert record.outcome is not None
    return PointResult(job.key, job.seed, job.parameters, EXIT_CODES[record.outcome],
                       str(folder.path.resolve()), results)


def finished_points(sweep_dir: Path) -> dict[str, PointResult]:
    """The points a sweep folder holds, by key (a torn last line is ignored)."""
    path = sweep_dir / POINTS_FILE
    if not path.exists():
        return {}
    done = {}
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            fields = json.loads(line)
        except json.JSONDecodeError:
            continue  # the line being written when the sweep was killed
        done[fields["key"]] = PointResult(**fields)
    return done


def _append(sweep_dir: Path, result: PointResult) -> None:
    with (sweep_dir / POINTS_FILE).open("a", encoding="utf-8") as file:
        file.write(json.dumps(asdict(result), allow_nan=False) + "\n")
        file.flush()
        os.fsync(file.fileno())


@contextmanager
def dask_client(workers: int | None, scheduler: str | None) -> Iterator[Any]:
    """A Dask client: on the cluster at `scheduler`, else on a LocalCluster of `workers`
    single-threaded worker processes (one per core by default) listening on loopback only,
    shut down on the way out."""
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=SCHEDULER_TIMEOUT_S)
        except (OSError, TimeoutError, ValueError) as error:
            raise SchedulerUnavailableError(f"cannot reach the Dask scheduler at {scheduler}: "
                                            f"{error}") from None
        try:
            yield client
        finally:
            client.close()
        return
    # Processes started here inherit SIGINT ignored: Ctrl-C at a terminal signals the whole
    # process group, and the sweep itself answers it (cancels, keeps what finished, shuts
    # the cluster down), not each worker with a traceback.
    with signals_handled(signal.SIG_IGN, signal.SIGINT):
        cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                               processes=True, host="127.0.0.1",
                               dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR)
    client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()


Progress = Callable[[int, int, PointResult, bool], None]
"""Called with (points done, points in all, the point just finished, whether it was kept:
False for a point that could not run at all, e.g. its worker died; a rerun runs it again)."""


def run_points(design: SweepDesign, sweep_dir: Path, *, out_dir: Path, sweep_id: str,
               config_file: Path | None, workers: int | None, scheduler: str | None,
               progress: Progress, index: str | None = None,
               render_reports: bool = False, client: Any = None) -> dict[str, PointResult]:
    """Run every point of `design` not yet in `sweep_dir`; every kept point's result by key.

    Ctrl-C cancels what is still running and shuts the cluster down; what finished stays.
    A point whose task could not run (its worker died, the package is missing on a remote
    worker) is not kept: the progress callback hears of it and a rerun runs it again.
    `client`: a Dask client of the caller's to run on (kept open), else one is made from
    `workers` and `scheduler` and shut down at the end.
    """
    from distributed import as_completed

    sweep_dir.mkdir(parents=True, exist_ok=True)
    points = design.points()
    done = finished_points(sweep_dir)
    todo = [p for p in points if p.key not in done]
    jobs = [replace(_job(design, p, out_dir, sweep_id, config_file, index),
                    render_reports=render_reports) for p in todo]
    if jobs:
        by_key = {j.key: j for j in jobs}
        with nullcontext(client) if client is not None else dask_client(
                workers, scheduler) as client:
            futures = client.map(run_point, jobs, key=[f"point-{sweep_id}-{j.key}" for j in jobs],
                                 pure=False)
            keys = {future.key: job.key for future, job in zip(futures, jobs, strict=True)}
            try:
                for future in as_completed(futures):
                    try:
                        result: PointResult = future.result()
                    except Exception as error:  # no result at all: not kept, rerun runs it
                        job = by_key[keys[future.key]]
                        lost = PointResult(job.key, job.seed, job.parameters, 3, None, None,
                                           f"not run: {type(error).__name__}: {error}")
                        progress(len(points) - len(by_key), len(points), lost, False)
                        continue
                    _append(sweep_dir, result)
                    done[result.key] = result
                    by_key.pop(result.key, None)
                    progress(len(points) - len(by_key), len(points), result, True)
            except BaseException:
                client.cancel(futures)
                raise
    return {p.key: done[p.key] for p in points if p.key in done}


def _job(design: SweepDesign, point: Point, out_dir: Path, sweep_id: str,
         config_file: Path | None, index: str | None) -> PointJob:
    return PointJob(design.procedure, None if config_file is None else str(config_file.resolve()),
                    point.key, point.sets, point.seed, dict(point.parameters),
                    str(out_dir.resolve()), sweep_id, index)
