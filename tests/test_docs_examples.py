"""Every `bench` example line of README.md and of `bench --help` runs as written.

A `bench run` example gets a short schedule appended (--set, as the README allows), RUN and
RUN_A/RUN_B are the runs the examples made, `bench sim` is started and stopped. An example
that cannot run here is listed in NOT_RUN with the reason: a new example is never skipped
silently, because the examples found must be exactly those run plus those listed.
"""

from __future__ import annotations

import os
import re
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bench.cli import EXAMPLES

ROOT = Path(__file__).resolve().parents[1]
SHORT = {
    "drive-check": (),
    "spring-calibration": ("procedure.steps=3", "procedure.move_speed_mm_s=40.0",
                           "procedure.settle_s=0.2", "procedure.average_s=0.2",
                           "procedure.tare_s=0.1", "procedure.pose_average_s=0.2"),
    "vsa-datasheet": ("procedure.torque_deformation.preset_fractions=[0.0, 1.0]",
                      "procedure.torque_deformation.approaches=1",
                      "procedure.settling.hold_s=0.2", "procedure.limits.hold_s=0.15",
                      "procedure.limits.ramp_s=1.0"),
    "torque-deformation": ("procedure.preset_fractions=[0.0, 1.0]", "procedure.approaches=1"),
    "stiffness-settling": ("procedure.hold_s=0.2",),
    "stiffness-modulation": ("procedure.settle_s=0.3", "procedure.average_s=0.3",
                             "procedure.move_speed_mm_s=40.0",
                             "procedure.perturbation_directions=2", "procedure.n_starts=2"),
    "circle-tracking": ("procedure.n_points=40", "procedure.dt_s=0.3",
                        "procedure.max_speed_mm_s=40.0", "procedure.move_speed_mm_s=40.0",
                        "procedure.settle_s=0.3"),
}
"""--set overrides that shorten each procedure's schedule for the example runs."""
NOT_RUN = {
    "bench run drive-check --view": "spawns a rerun viewer window (needs a display); "
                                    "tests/bench/test_lab_outputs.py streams --view URL to a "
                                    "viewer process instead",
    "pip install -e '.[test]' && bench run vsa-datasheet": "installs the package; the "
                                                           "`bench run vsa-datasheet` part runs",
    **dict.fromkeys((
        "bench sweep spring-calibration --seeds 40 --set procedure.steps=5",
        "bench sweep vsa-datasheet --grid plant.harmonic_ratio=80.0,100.0,120.0",
        "bench sweep torque-deformation --sample plant.link.test_mass_kg='uniform(3,7)' "
        "--samples 8"),
        "a sweep of many runs of a minute or more each; the drive-check sweep example runs, "
        "tests/bench/sweep runs sweeps on a LocalCluster, benchmarks/sweep_coverage.py the "
        "40-seed ones"),
    "bench sweep vsa-datasheet --seeds 50 --scheduler tcp://SCHEDULER:8786 --out /shared/runs":
        "needs a Dask cluster on other machines",
    **dict.fromkeys((
        "bench run vsa-datasheet --index postgresql://bench@archive.lab:5432/stiffbench",
        "bench runs --index postgresql://bench@archive.lab/stiffbench --procedure "
        "vsa-datasheet"),
        "needs the lab's PostgreSQL server; tests/bench/test_archive.py runs the same "
        "commands against a server it starts"),
}
"""Example lines not run here, with the reason."""


def readme_examples() -> list[str]:
    """The `bench ...` lines of README.md's indented code blocks (comments cut)."""
    lines = []
    for line in (ROOT / "README.md").read_text().splitlines():
        if line.startswith("    ") and ("bench " in line.split("#")[0]):
            command = re.split(r"\s+#\s", line)[0].strip()
            if command.startswith(("bench ", "pip install")):
                lines.append(command)
    return lines


def help_examples() -> list[str]:
    """The example lines of `bench --help`."""
    return [line.strip() for line in EXAMPLES.splitlines()[1:] if line.strip()]


def _environment() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(ROOT),
            "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}


def _bench(argv: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "bench.cli", *argv], capture_output=True,
                          text=True, timeout=900, check=False, cwd=cwd, env=_environment())


def _run_folders(cwd: Path) -> dict[str, list[Path]]:
    runs: dict[str, list[Path]] = {}
    for folder in sorted((cwd / "runs").glob("*-*")):
        if (folder / "results.json").exists():
            procedure = re.sub(r"^\d{8}-\d{6}-", "", folder.name)
            runs.setdefault(re.sub(r"-\d+$", "", procedure), []).append(folder)
    return runs


def _argv(example: str, cwd: Path) -> list[str]:
    argv = shlex.split(example)[1:]
    if argv[0] == "run":
        argv += [item for s in SHORT[argv[1]] for item in ("--set", s)]
    spring = _run_folders(cwd).get("spring-calibration", [])  # run twice by the examples
    replacements = {"RUN_A": spring[0].name if spring else "RUN_A",
                    "RUN_B": spring[-1].name if spring else "RUN_B",
                    "RUN": spring[-1].name if spring else "RUN"}
    return [replacements.get(a, a) for a in argv]


def _sim(argv: list[str], cwd: Path) -> None:
    process = subprocess.Popen([sys.executable, "-m", "bench.cli", *argv], cwd=cwd,
                               env=_environment(), stdout=subprocess.PIPE, text=True)
    assert process.stdout is not None
    assert "serving on" in process.stdout.readline()
    process.send_signal(signal.SIGINT)
    assert process.wait(timeout=30) == 0


def _examples() -> list[str]:
    """Every example line found, in order, once."""
    return list(dict.fromkeys(readme_examples() + help_examples()))


HISTORY_RUNS = ("bench run spring-calibration",)
"""Plain runs the history examples need in their own folder (RUN_A, RUN_B, RUN, compare)."""


def _plain_runs() -> list[str]:
    """The `bench run PROCEDURE` examples without options, each run in a folder of its own."""
    return [e for e in _examples() if re.fullmatch(r"bench run [\w-]+", e)
            and e not in NOT_RUN and e not in HISTORY_RUNS]


def _run_example(example: str, cwd: Path) -> None:
    """Run one example line in `cwd` and check it ran as written."""
    argv = _argv(example, cwd)
    if argv[0] == "sim":
        _sim(argv, cwd)
        return
    started = time.perf_counter()
    done = _bench(argv, cwd)
    print(f"{time.perf_counter() - started:6.1f} s  {example}")  # shown with -s
    assert "Traceback" not in done.stderr, example
    if argv[0] == "run":  # a run of a short schedule may FAIL a limit: it still ran
        assert done.returncode in (0, 1), f"{example}: {done.stderr}"
        assert done.stdout.splitlines()[-1].split()[1] == argv[1], example
    else:
        assert done.returncode == 0, f"{example}: {done.stderr}"


def test_examples_found_are_run_or_listed() -> None:
    examples = _examples()
    assert set(NOT_RUN) <= set(examples), "an example listed in NOT_RUN is gone"
    assert set(HISTORY_RUNS) <= set(examples), "a run the history examples need is gone"


@pytest.mark.parametrize("example", _plain_runs())
def test_procedure_example_runs_as_written(example: str, tmp_path: Path) -> None:
    _run_example(example, tmp_path)
    assert _run_folders(tmp_path)[example.split()[-1]]


def test_every_other_example_runs_as_written(tmp_path: Path) -> None:
    plain = set(_plain_runs())
    runnable = [e for e in _examples() if e not in NOT_RUN and e not in plain]
    for example in sorted(runnable, key=lambda e: not e.startswith("bench run")):
        _run_example(example, tmp_path)
    assert {"drive-check", "spring-calibration"} <= set(_run_folders(tmp_path))


@pytest.mark.parametrize("command", [["--help"], ["run", "--help"], ["runs", "--help"],
                                     ["compare", "--help"]])
def test_help_answers(command: list[str]) -> None:
    done = _bench(command, ROOT)
    assert done.returncode == 0 and "usage: bench" in done.stdout
