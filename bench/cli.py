"""The `bench` command: list procedures, serve a simulated bench, run procedures, list runs.

Exit codes: 0 PASS, 1 FAIL (a limit failed), 2 bad input, 3 aborted (fault, lost node,
interrupt). Every error is one line on stderr naming the problem, never a traceback.
Each command imports what it needs when it runs, so `bench --help`, `bench list` and
`bench show` answer at once.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from importlib.metadata import version
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

from procedures.registry import PROCEDURES, get_procedure
from protocols.errors import EXIT_ABORTED, EXIT_BAD_INPUT, EXIT_PASS, StiffBenchError

if TYPE_CHECKING:
    from pydantic import BaseModel

DEFAULT_OUT = Path("runs")


class OneLineParser(argparse.ArgumentParser):
    """argparse whose usage errors are one line on stderr and exit 2."""

    def error(self, message: str) -> NoReturn:
        """Print `bench: error: message` and exit with the bad-input code."""
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def _config_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", type=Path, help="TOML config merged over the bench default")
    parser.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                        help="override a config value (TOML literal), e.g. procedure.cycles=3")
    parser.add_argument("--seed", type=int, help="seed of the simulated plant (sim.seed)")
    parser.add_argument("--realtime", action="store_true",
                        help="SYNC on the wall clock instead of lock-step")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of `bench`."""
    parser = OneLineParser(prog="bench", description=__doc__.split("\n\n")[0],
                           epilog="exit codes: 0 PASS, 1 FAIL, 2 bad input, 3 aborted")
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
    run.add_argument("--out", type=Path, default=DEFAULT_OUT, help="folder of run folders")
    _config_arguments(run)
    runs = commands.add_parser("runs", help="list past runs from OUT/index.sqlite")
    runs.add_argument("--out", type=Path, default=DEFAULT_OUT, help="folder of run folders")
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
    print("\nmeasurements (unit) [low, high]:")
    for m in cls.measurements:
        limits = f"[{'' if m.low is None else m.low}, {'' if m.high is None else m.high}]"
        print(f"  {m.name} ({m.unit or '-'}) {limits}  {m.description}")
    return EXIT_PASS


def _runs(out_dir: Path) -> int:
    from bench import index

    runs = index.list_runs(out_dir)
    if not runs:
        print(f"no runs indexed in {out_dir}")
    for run in runs:
        verdict = f"{run.passed}/{run.measured} in limits"
        print(f"{run.run_id}  {run.procedure}  {run.bench}  {run.outcome:<7}  {verdict}  "
              f"{run.folder}" + (f"  ({run.reason})" if run.reason else ""))
    return EXIT_PASS


def _run(args: argparse.Namespace) -> int:
    from bench.run_record import EXIT_CODES, Outcome
    from bench.session import RunRequest, run_procedure

    request = RunRequest(procedure=args.procedure, config_file=args.config,
                         sets=tuple(args.sets), bus=args.bus, out_dir=args.out,
                         seed=args.seed, realtime=args.realtime)
    record, folder = run_procedure(request, stdin=sys.stdin, stderr=sys.stderr)
    assert record.outcome is not None  # run_procedure finishes every record it returns
    print(f"{record.outcome} {record.procedure} {folder.path}")
    if record.outcome is not Outcome.PASS:
        print(f"bench: {str(record.outcome).lower()}: {record.reason}", file=sys.stderr)
    return EXIT_CODES[record.outcome]


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the `bench` console script; returns the exit code."""
    args = build_parser().parse_args(argv)
    try:
        if args.command == "list":
            return _list()
        if args.command == "show":
            return _show(args.procedure)
        if args.command == "runs":
            return _runs(args.out)
        if args.command == "sim":
            from bench.session import serve_sim

            serve_sim(args.bench, config_file=args.config, sets=tuple(args.sets),
                      bus=args.bus, seed=args.seed, realtime=args.realtime, ready=sys.stdout)
            return EXIT_PASS
        return _run(args)
    except BrokenPipeError:  # output cut short by `head` or a pager: not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_PASS
    except StiffBenchError as error:
        word = "error" if error.exit_code == EXIT_BAD_INPUT else "aborted"
        print(f"bench: {word}: {error}", file=sys.stderr)
        return error.exit_code
    except KeyboardInterrupt:  # before a run folder exists, or once its records are written
        print("bench: aborted: interrupted", file=sys.stderr)
        return EXIT_ABORTED
    except OSError as error:
        print(f"bench: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
