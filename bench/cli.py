"""The `bench` command: list and show procedures, serve a simulated bench, run procedures
and sweeps of them, list, compare, report and reindex runs.

Exit codes: 0 PASS, 1 FAIL (a limit failed), 2 bad input, 3 aborted (fault, lost node,
interrupt, disk full). Every error is one line on stderr naming the problem, never a
traceback. Each command imports what it needs when it runs, so `bench --help`, `bench list`
and `bench show` answer at once.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from datetime import datetime
from importlib.metadata import version
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

from procedures.registry import PROCEDURES, get_procedure
from protocols.errors import EXIT_BAD_INPUT, EXIT_PASS, BadInputError, StiffBenchError

if TYPE_CHECKING:
    from pydantic import BaseModel

    from bench.run_folder import RunFolder
    from bench.run_record import RunRecord

DEFAULT_OUT = Path("runs")
OUTCOMES = ("PASS", "FAIL", "ABORTED", "RUNNING", "INCOMPLETE")


class OneLineParser(argparse.ArgumentParser):
    """argparse whose usage errors are one line on stderr and exit 2."""

    def error(self, message: str) -> NoReturn:
        """Print `bench: error: message` and exit with the bad-input code."""
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def _config_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", type=Path, help="TOML config merged over the bench default")
    parser.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                        help="override a config value (TOML literal), e.g. sim.seed=3")
    parser.add_argument("--seed", type=int, help="seed of the simulated plant (sim.seed)")
    parser.add_argument("--realtime", action="store_true",
                        help="SYNC on the wall clock instead of lock-step")


def _out_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT,
                        help="folder of run folders (default: runs)")


def _index_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--index", metavar="URL|FILE",
                        help="run index: postgresql://USER@HOST/DB or a SQLite file (default: "
                             "[archive] url of the user config, else OUT/index.sqlite)")


def _date(text: str) -> datetime:
    try:
        parsed = datetime.fromisoformat(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is no date (YYYY-MM-DD[THH:MM])") from None
    return parsed if parsed.tzinfo is not None else parsed.astimezone()


EXAMPLES = """examples:
  bench list
  bench show drive-check
  bench run drive-check --dut SN-0042 --operator ada
  bench run spring-calibration --set procedure.steps=5
  bench sweep drive-check --grid procedure.csp_move_rad=0.5,1.0
  bench runs --sweep drive-check-0123456789
  bench runs --procedure drive-check --outcome PASS
  bench compare RUN_A RUN_B
  bench compare RUN --against last
  bench report RUN
  bench reindex
"""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of `bench`."""
    parser = OneLineParser(prog="bench", description=__doc__.split("\n\n")[0],
                           epilog="exit codes: 0 PASS, 1 FAIL, 2 bad input, 3 aborted\n\n"
                                  + EXAMPLES,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version",
                        version=f"bench (stiffbench) {version('stiffbench')}")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    commands.add_parser("list", help="list procedures with description and default bench")
    show = commands.add_parser("show", help="a procedure's parameters and measurements")
    show.add_argument("procedure", help="procedure name (see `bench list`)")
    sim = commands.add_parser("sim", help="serve a simulated bench's devices on a bus")
    sim.add_argument("bench", help="bench name, e.g. single-drive")
    sim.add_argument("--bus", required=True, help="bus spec, e.g. remote:ws://127.0.0.1:54701/")
    _config_arguments(sim)
    run = commands.add_parser("run", help="run a procedure and write a run folder")
    run.add_argument("procedure", help="procedure name (see `bench list`)")
    run.add_argument("--bus", help="bus spec; without it the simulated bench runs in-process")
    _out_argument(run)
    run.add_argument("--dut", help="serial of the device under test (run.dut)")
    run.add_argument("--operator", help="who runs it (run.operator)")
    run.add_argument("--view", nargs="?", const="spawn", metavar="URL",
                     help="stream the run live to a rerun viewer: spawn one, or connect to "
                          "URL (rerun+http://HOST:PORT/proxy, HOST:PORT or PORT)")
    _index_argument(run)
    _config_arguments(run)
    sweep = commands.add_parser(
        "sweep", help="run a procedure over a grid, random samples and seeds on Dask",
        description="Every point is an independent lock-step simulated run with its own run "
                    "folder; a rerun of the same sweep runs only the points it lacks.")
    sweep.add_argument("target", metavar="PROCEDURE|SWEEP.toml",
                       help="procedure name, or a sweep TOML file (bench.sweep.design)")
    sweep.add_argument("--grid", action="append", default=[], metavar="KEY=V1,V2,...",
                       help="grid over a config key (values TOML literals); repeatable")
    sweep.add_argument("--sample", action="append", default=[], metavar="KEY=DIST",
                       help="random key: uniform(a,b), loguniform(a,b), normal(mean,std)")
    sweep.add_argument("--samples", type=int, help="random draws of the --sample keys (1)")
    sweep.add_argument("--seeds", type=int, help="seeds 0 .. N-1 per point (1)")
    sweep.add_argument("--design-seed", type=int, help="seed of the random draws (0)")
    sweep.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                       help="override a config value of every point (TOML literal)")
    sweep.add_argument("--config", type=Path, help="TOML config merged over the bench default")
    sweep.add_argument("--id", dest="sweep_id", help="name of the sweep (default: derived "
                                                     "from the design and the config file)")
    sweep.add_argument("--workers", type=int, help="worker processes of the local cluster "
                                                   "(default: one per core)")
    sweep.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                       help="run on an existing Dask cluster instead of a local one")
    sweep.add_argument("--point-reports", action="store_true",
                       help="render every point's report.html/.pdf too (slower; by default "
                            "`bench report RUN` renders one from its folder when wanted)")
    _out_argument(sweep)
    _index_argument(sweep)
    runs = commands.add_parser("runs", help="list past runs (filters combine)")
    _out_argument(runs)
    runs.add_argument("--procedure", help="only runs of this procedure")
    runs.add_argument("--dut", help="only runs of this DUT serial")
    runs.add_argument("--outcome", type=str.upper, choices=OUTCOMES, help="only this outcome")
    runs.add_argument("--since", type=_date, help="started on or after (YYYY-MM-DD[THH:MM])")
    runs.add_argument("--until", type=_date, help="started on or before (YYYY-MM-DD[THH:MM])")
    runs.add_argument("--sweep", metavar="ID", help="only the runs of this sweep")
    _index_argument(runs)
    compare = commands.add_parser("compare", help="two runs side by side: measurements, "
                                                  "differences, significance at 95 %%")
    compare.add_argument("runs", nargs="+", metavar="RUN",
                         help="run folder or run id: RUN_A RUN_B, or RUN with --against")
    compare.add_argument("--against", choices=("last",),
                         help="last: compare RUN with the last PASS of its procedure and DUT")
    _out_argument(compare)
    _index_argument(compare)
    report = commands.add_parser("report", help="rebuild report.html and report.pdf of a run")
    report.add_argument("run", metavar="RUN", help="run folder or run id")
    _out_argument(report)
    reindex = commands.add_parser("reindex", help="recover killed runs' folders and fill the "
                                                  "index (OUT/index.sqlite or the archive) "
                                                  "from the run folders")
    _out_argument(reindex)
    _index_argument(reindex)
    return parser


def _list() -> int:
    width = max(len(name) for name in PROCEDURES)
    bench_width = max(len(entry.default_bench) for entry in PROCEDURES.values()) + 2
    for name, entry in PROCEDURES.items():
        print(f"{name:<{width}}  {'[' + entry.default_bench + ']':<{bench_width}}  "
              f"{entry.description}")
    return EXIT_PASS


_BOUNDS = {"gt": ">", "ge": ">=", "lt": "<", "le": "<="}


def _parameter_lines(model: type[BaseModel], prefix: str = "") -> list[str]:
    """One line per parameter of `model` (nested models flattened to dotted keys)."""
    from pydantic import BaseModel

    lines = []
    for name, field in model.model_fields.items():
        default = field.get_default(call_default_factory=True)
        if isinstance(default, BaseModel):
            lines += _parameter_lines(type(default), f"{prefix}{name}.")
            continue
        bounds = [f"{symbol} {getattr(m, key)}" for m in field.metadata
                  for key, symbol in _BOUNDS.items() if hasattr(m, key)]
        lines.append(f"  {prefix}{name} = {default!r}"
                     + (f"  ({', '.join(bounds)})" if bounds else "")
                     + (f"  {field.description}" if field.description else ""))
    return lines


def _show(name: str) -> int:
    entry = get_procedure(name)
    cls = entry.load()
    print(f"{entry.name}: {entry.description}\ndefault bench: {entry.default_bench}\n"
          f"\nparameters (--set procedure.KEY=VALUE):")
    print("\n".join(_parameter_lines(cls.parameters)))
    print("\nmeasurements (unit) [low, high] (override: [limits] NAME = { low, high }):")
    heads = [f"  {m.name} ({m.unit or '-'}) [{'' if m.low is None else m.low}, "
             f"{'' if m.high is None else m.high}]" for m in cls.measurements]
    width = max(map(len, heads), default=0)
    for head, m in zip(heads, cls.measurements, strict=True):
        print(f"{head:<{width}}  {m.description}".rstrip())
    return EXIT_PASS


def _runs(args: argparse.Namespace) -> int:
    from bench import index
    from bench.formatting import text_table
    from bench.recovery import run_folders

    out_dir: Path = args.out
    wanted = index.RunFilter(args.procedure, args.dut, args.outcome, args.since, args.until,
                             args.sweep)
    try:
        indexed = {run.key: run for run in index.list_runs(out_dir, args.index,
                                                           sweep=args.sweep)}
    except index.IndexUnavailableError as error:
        print(f"bench: warning: {error}; listing the run folders instead "
              f"(`bench reindex --out {out_dir}` rebuilds the index)", file=sys.stderr)
        indexed = {}
    folders = {index.run_key(run.record.run_id, run.record.started_utc): run
               for run in run_folders(out_dir)}
    rows, unindexed = [], 0
    for run_id in sorted(set(indexed) | set(folders),
                         key=lambda r: (indexed[r].started_utc if r in indexed
                                        else folders[r].record.started_utc, r)):
        entry = indexed.get(run_id)
        found = folders.get(run_id)
        if entry is None and found is not None:
            unindexed += 1
            record = found.record
            limited = record.limited()
            entry = index.IndexedRun(
                record.run_id, record.started_utc, record.procedure, record.bench,
                str(record.outcome), record.reason, str(found.folder.path),
                record.metadata.dut, record.metadata.operator,
                sum(m.passed is True for m in limited), len(limited), record.metadata.sweep,
                record.metadata.station, record.metadata.host)
        elif entry is not None and found is not None and entry.outcome != str(
                found.record.outcome):
            entry = index.IndexedRun(**{**entry.__dict__, "outcome": str(found.record.outcome),
                                        "reason": found.record.reason})
        assert entry is not None
        if wanted.matches(entry):
            rows.append(entry)
    if not rows:
        print(f"no runs in {out_dir}" + (" match" if indexed or folders else ""))
        return EXIT_PASS
    print(text_table(
        ("run id", "started (UTC)", "procedure", "DUT", "outcome", "measurements", "folder",
         "reason"),
        [(r.run_id, r.started_utc[:19], r.procedure, r.dut or "—", r.outcome,
          f"{r.passed}/{r.limited} in limits", r.folder, r.reason) for r in rows],
        numeric=[False, False, False, False, False, True, False, False]))
    if unindexed:
        print(f"({unindexed} run folder(s) not in the index: `bench reindex --out {out_dir}` "
              "adds them)")
    return EXIT_PASS


class UnknownRunError(BadInputError):
    """A RUN argument that names no run folder."""


def resolve_run(reference: str, out_dir: Path) -> RunFolder:
    """The run folder a RUN argument names: a folder path, or a run id under `out_dir`."""
    from bench.run_folder import RunFolder

    for candidate in (Path(reference), out_dir / reference):
        if (candidate / "results.json").is_file():
            return RunFolder(candidate.resolve())
    raise UnknownRunError(f"no run folder {reference!r} (neither a folder with results.json "
                          f"nor a run id in {out_dir})")


def _archived(out_dir: Path, index_location: str | None, **where: str
              ) -> list[tuple[RunRecord, str]]:
    """Runs the index holds (record, folder); none, with a warning, when it is unavailable."""
    from bench import index

    try:
        return index.archived_records(out_dir, index_location, **where)
    except index.IndexUnavailableError as error:
        print(f"bench: warning: {error}; comparing from the run folders only", file=sys.stderr)
        return []


def _from_folder_or_archive(record: RunRecord, folder: str) -> tuple[RunRecord, Path]:
    """A run the index found: its folder's record where the folder is here, else the
    index's (measurements and metadata; no signals to overlay)."""
    from bench.recovery import read_record
    from bench.run_folder import RunFolder

    path = Path(folder)
    if folder and (path / "results.json").is_file():
        return read_record(RunFolder(path)), path
    return record, path


def _named_run(reference: str, out_dir: Path, index_location: str | None
               ) -> tuple[RunRecord, Path]:
    """A RUN argument's record and folder: a folder, a run id under `out_dir`, or a run id
    in the index (the newest of that id)."""
    from bench.recovery import read_record

    try:
        folder = resolve_run(reference, out_dir)
    except UnknownRunError:
        found = _archived(out_dir, index_location, run_id=reference)
        if not found:
            raise
        return _from_folder_or_archive(*found[-1])
    return read_record(folder), folder.path


def _last_pass(record: RunRecord, out_dir: Path, index_location: str | None
               ) -> tuple[RunRecord, Path]:
    from bench.index import run_key
    from bench.recovery import run_folders

    def earlier(other: RunRecord) -> bool:
        return (other.procedure == record.procedure and other.outcome == "PASS"
                and other.metadata.dut == record.metadata.dut
                and run_key(other.run_id, other.started_utc)
                != run_key(record.run_id, record.started_utc)
                and other.started_utc <= record.started_utc)

    candidates = {run_key(r.run_id, r.started_utc): (r, folder) for r, folder in _archived(
        out_dir, index_location, procedure=record.procedure, outcome="PASS") if earlier(r)}
    candidates.update({run_key(run.record.run_id, run.record.started_utc):
                       (run.record, str(run.folder.path))
                       for run in run_folders(out_dir) if earlier(run.record)})
    if not candidates:
        raise UnknownRunError(f"no earlier PASS of {record.procedure} for DUT "
                              f"{record.metadata.dut or '(none)'} in {out_dir} or its index")
    best = max(candidates.values(), key=lambda found: (found[0].started_utc, found[0].run_id))
    return _from_folder_or_archive(*best)


def _compare(args: argparse.Namespace) -> int:
    from bench.compare import compare, comparison_path, comparison_text, write_comparison

    if args.against is None and len(args.runs) != 2:
        raise UnknownRunError("compare takes two runs (RUN_A RUN_B), or one with --against")
    if args.against is not None and len(args.runs) != 1:
        raise UnknownRunError("compare --against last takes one run")
    record_b, folder_b = _named_run(args.runs[-1], args.out, args.index)
    if args.against is None:
        record_a, folder_a = _named_run(args.runs[0], args.out, args.index)
    else:
        record_a, folder_a = _last_pass(record_b, args.out, args.index)
    rows = compare(record_a, record_b)
    print(comparison_text(record_a, record_b, rows))
    path = write_comparison(comparison_path(args.out, record_a, record_b), record_a, record_b,
                            rows, (folder_a, folder_b))
    print(f"comparison report {path.resolve()}")
    return EXIT_PASS


def _report(args: argparse.Namespace) -> int:
    from bench.report import rebuild_reports

    folder = resolve_run(args.run, args.out)
    rebuild_reports(folder)
    print(f"{folder.report}\n{folder.report_pdf}")
    return EXIT_PASS


def _reindex(out_dir: Path, index_location: str | None) -> int:
    from bench.archive import archive_location
    from bench.recovery import reindex

    done = reindex(out_dir, index_location)
    if done.set_aside is not None:
        print(f"unreadable index moved to {done.set_aside}")
    for run_id in done.recovered:
        print(f"recovered {run_id} as INCOMPLETE")
    print(f"indexed {done.indexed} run(s) in "
          f"{archive_location(out_dir, index_location).describe()}")
    return EXIT_PASS


def _summary(record: RunRecord) -> str:
    """The key measurements with units, 95 % intervals, limits and verdicts."""
    from bench.formatting import format_limits, format_uncertainty, text_table

    rows = [(name, m.value, m.unit or "—", format_uncertainty(m.value, m.half_width95),
             format_limits(m.low, m.high), m.verdict)
            for name, m in record.measurements.items()]
    return text_table(("measurement", "value", "unit", "95 %", "limits", "verdict"), rows,
                      numeric=[False, True, False, False, False, False])


def _run(args: argparse.Namespace) -> int:
    from bench.run_record import EXIT_CODES, Outcome
    from bench.session import RunRequest, run_procedure

    request = RunRequest(procedure=args.procedure, config_file=args.config,
                         sets=tuple(args.sets), bus=args.bus, out_dir=args.out,
                         seed=args.seed, realtime=args.realtime, dut=args.dut,
                         operator=args.operator, view=args.view, index=args.index)
    record, folder = run_procedure(request, stdin=sys.stdin, stderr=sys.stderr,
                                   stdout=sys.stdout)
    if record.measurements:
        print(_summary(record))
    print(f"{record.outcome} {record.procedure} {folder.path}")
    if record.outcome is not Outcome.PASS:
        print(f"bench: {str(record.outcome).lower()}: {record.reason}", file=sys.stderr)
    return EXIT_CODES[record.outcome]


def _sweep(args: argparse.Namespace) -> int:
    from bench.sweep.command import SweepRequest, outcome_line, run_sweep
    from bench.sweep.coverage import coverage
    from bench.sweep.design import design_from_file, design_from_options, with_options
    from bench.sweep.report import coverage_table

    options = {"sets": args.sets, "grid": args.grid, "sample": args.sample,
               "samples": args.samples, "seeds": args.seeds, "design_seed": args.design_seed}
    if args.target.endswith(".toml") or Path(args.target).is_file():
        design = with_options(design_from_file(Path(args.target)), **options)
    else:
        design = design_from_options(args.target, **{
            **options, "samples": args.samples or 1, "seeds": args.seeds or 1,
            "design_seed": args.design_seed or 0})
    if args.workers is not None and args.workers < 1:
        from bench.config import ConfigError

        raise ConfigError(f"--workers {args.workers}: must be >= 1")
    request = SweepRequest(design, config_file=args.config, out_dir=args.out,
                           sweep_id=args.sweep_id, workers=args.workers,
                           scheduler=args.scheduler, index=args.index,
                           point_reports=args.point_reports,
                           command=" ".join(["bench", *sys.argv[1:]]))
    outcome = run_sweep(request, sys.stdout)
    found = coverage(outcome.rows)
    if found and not outcome.interrupted:
        from bench.formatting import text_table

        table = coverage_table(found)
        print(text_table(table.header, list(table.rows), numeric=[
            False, False, False, True, True, True, False, False]))
    print(outcome_line(outcome))
    return outcome.exit_code


def _dispatch(args: argparse.Namespace) -> int:
    if args.command == "list":
        return _list()
    if args.command == "show":
        return _show(args.procedure)
    if args.command == "runs":
        return _runs(args)
    if args.command == "sweep":
        return _sweep(args)
    if args.command == "compare":
        return _compare(args)
    if args.command == "report":
        return _report(args)
    if args.command == "reindex":
        return _reindex(args.out, args.index)
    if args.command == "sim":
        from bench.session import serve_sim

        serve_sim(args.bench, config_file=args.config, sets=tuple(args.sets),
                  bus=args.bus, seed=args.seed, realtime=args.realtime, ready=sys.stdout)
        return EXIT_PASS
    return _run(args)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the `bench` console script; returns the exit code."""
    args = build_parser().parse_args(argv)
    try:
        return _dispatch(args)
    except BrokenPipeError:  # output cut short by `head` or a pager: not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_PASS
    except StiffBenchError as error:
        word = "error" if error.exit_code == EXIT_BAD_INPUT else "aborted"
        print(f"bench: {word}: {error}", file=sys.stderr)
        return error.exit_code
    except OSError as error:
        from bench.run_folder import DiskFullError, is_disk_full

        if is_disk_full(error):
            print(f"bench: aborted: {DiskFullError.of(error, args.__dict__.get('out', Path()))}",
                  file=sys.stderr)
            return DiskFullError.exit_code
        print(f"bench: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
