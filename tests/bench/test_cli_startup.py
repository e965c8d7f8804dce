"""`bench --help`, `bench list` and `bench show` answer at once: lazy imports, < 1 s wall."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HEAVY = ("numpy", "pyarrow", "matplotlib", "rerun", "weasyprint", "rich", "cantools", "can")


def test_importing_the_cli_loads_no_heavy_package() -> None:
    code = f"import sys, bench.cli; print([m for m in {HEAVY!r} if m in sys.modules])"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True, cwd=ROOT, env={"PYTHONPATH": str(ROOT)})
    assert done.stdout.strip() == "[]"


def test_bench_list_answers_within_a_second() -> None:
    def wall_s() -> float:
        started = time.perf_counter()
        subprocess.run([sys.executable, "-m", "bench.cli", "list"], capture_output=True,
                       check=True, cwd=ROOT, env={"PYTHONPATH": str(ROOT)})
        return time.perf_counter() - started

    assert min(wall_s() for _ in range(3)) < 1.0  # best of 3: the machine is shared
