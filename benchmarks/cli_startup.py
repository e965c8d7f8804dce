"""How fast `bench` answers: wall time of `bench --help`, `bench list`, `bench show` (a
fresh interpreter each, as a user types them) and the import time of the CLI module.

    python benchmarks/cli_startup.py [--repeats 7]

Prints min/median/max per command over the repeats, the import time `python -X importtime`
reports for `bench.cli` (cumulative, us), and which heavy packages `import bench.cli` pulls
in (none is the goal: numpy, pyarrow, matplotlib, rerun, weasyprint, rich and cantools load
only in the commands that use them).
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
COMMANDS = (["--help"], ["list"], ["show", "drive-check"], ["show", "vsa-datasheet"],
            ["show", "circle-tracking"])
HEAVY = ("numpy", "scipy", "pyarrow", "matplotlib", "rerun", "weasyprint", "rich", "cantools",
         "canopen", "can", "pydantic")


def _environment() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(ROOT)}


def wall_s(argv: list[str]) -> float:
    """Wall time (s) of `python -m bench.cli ARGV` in a fresh interpreter."""
    started = time.perf_counter()
    subprocess.run([sys.executable, "-m", "bench.cli", *argv], capture_output=True,
                   check=True, env=_environment(), cwd=ROOT)
    return time.perf_counter() - started


def import_time_us() -> int:
    """Cumulative import time of bench.cli (us), from `python -X importtime`."""
    done = subprocess.run([sys.executable, "-X", "importtime", "-c", "import bench.cli"],
                          capture_output=True, text=True, check=True, env=_environment(),
                          cwd=ROOT)
    for line in done.stderr.splitlines():
        match = re.match(r"import time:\s+\d+ \|\s+(\d+) \|\s+bench\.cli$", line)
        if match:
            return int(match.group(1))
    raise RuntimeError("bench.cli not in the importtime report")


def heavy_imports() -> list[str]:
    """The heavy packages `import bench.cli` loads."""
    code = ("import sys, bench.cli; print(' '.join(m for m in " + repr(HEAVY)
            + " if m in sys.modules))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True, env=_environment(), cwd=ROOT)
    return done.stdout.split()


def main() -> None:
    """Run the measurements and print them."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    for argv in COMMANDS:
        times = sorted(wall_s(argv) for _ in range(args.repeats))
        print(f"bench {' '.join(argv):<18} wall s: min {times[0]:.3f}  median "
              f"{statistics.median(times):.3f}  max {times[-1]:.3f}")
    imports = sorted(import_time_us() for _ in range(args.repeats))
    print(f"import bench.cli cumulative: min {imports[0] / 1e3:.1f} ms  median "
          f"{statistics.median(imports) / 1e3:.1f} ms")
    print(f"heavy packages imported by bench.cli: {heavy_imports() or 'none'}")


if __name__ == "__main__":
    main()
