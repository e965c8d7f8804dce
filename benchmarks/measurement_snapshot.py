"""Same seed, same measurements: run every procedure at a short schedule and keep what it
measured, so two versions of the code can be compared.

    python benchmarks/measurement_snapshot.py --out A.json        # on one version
    python benchmarks/measurement_snapshot.py --out B.json        # on another
    python benchmarks/measurement_snapshot.py --compare A.json B.json

Each run goes through the `bench` command line (the interface both versions share), with a
fixed seed; the snapshot holds every run's outcome, reason, measurements and fits.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

SEED = 3
SCHEDULES: dict[str, tuple[str, ...]] = {
    "drive-check": (),
    "torque-deformation": ("procedure.preset_fractions=[0.0, 1.0]", "procedure.approaches=1"),
    "stiffness-settling": ("procedure.hold_s=0.1",),
    "vsa-datasheet": ("procedure.torque_deformation.preset_fractions=[0.0, 1.0]",
                      "procedure.torque_deformation.approaches=1",
                      "procedure.settling.hold_s=0.1", "procedure.limits.hold_s=0.15",
                      "procedure.limits.ramp_s=1.0"),
    "spring-calibration": ("procedure.steps=3", "procedure.move_speed_mm_s=40.0",
                           "procedure.settle_s=0.2", "procedure.average_s=0.2",
                           "procedure.tare_s=0.2", "procedure.pose_average_s=0.2"),
    "stiffness-modulation": ("procedure.settle_s=0.3", "procedure.average_s=0.3",
                             "procedure.move_speed_mm_s=40.0", "procedure.n_starts=2"),
    "circle-tracking": ("procedure.n_points=48", "procedure.dt_s=0.3",
                        "procedure.max_speed_mm_s=40.0", "procedure.move_speed_mm_s=40.0",
                        "procedure.settle_s=0.3"),
}
"""The shortest schedule of each procedure that still runs every step."""


def run_one(procedure: str, sets: tuple[str, ...], out: Path) -> dict[str, object]:
    """One `bench run` at SEED; the measurements, fits and outcome of its results.json."""
    command = [sys.executable, "-m", "bench.cli", "run", procedure, "--out", str(out),
               "--seed", str(SEED), *(arg for s in sets for arg in ("--set", s))]
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    folders = sorted(p for p in out.iterdir() if p.is_dir() and procedure in p.name)
    if not folders:
        return {"exit_code": done.returncode, "stderr": done.stderr.strip()}
    results = json.loads((folders[-1] / "results.json").read_text())
    return {"exit_code": done.returncode, "outcome": results["outcome"],
            "reason": results["reason"],
            "measurements": {k: v["value"] for k, v in results["measurements"].items()},
            "fits": results["fits"]}


def snapshot() -> dict[str, object]:
    """Every procedure's figures at its short schedule."""
    with tempfile.TemporaryDirectory() as tmp:
        runs = {}
        for procedure, sets in SCHEDULES.items():
            out = Path(tmp) / procedure
            out.mkdir()
            runs[procedure] = run_one(procedure, sets, out)
            print(f"{procedure}: {runs[procedure].get('outcome')} "
                  f"{runs[procedure].get('reason', '')}", file=sys.stderr)
    return {"seed": SEED, "runs": runs}


def _differences(path: str, a: object, b: object) -> list[tuple[str, str, float]]:
    """(path, description, relative difference) of every value that differs."""
    if isinstance(a, dict) and isinstance(b, dict):
        return [d for key in sorted(set(a) | set(b))
                for d in _differences(f"{path}.{key}", a.get(key), b.get(key))]
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return [d for i, (x, y) in enumerate(zip(a, b, strict=True))
                for d in _differences(f"{path}[{i}]", x, y)]
    if a == b:
        return []
    if isinstance(a, int | float) and isinstance(b, int | float):
        scale = max(abs(a), abs(b))
        return [(path, f"{a!r} != {b!r}", abs(a - b) / scale if scale else 0.0)]
    return [(path, f"{a!r} != {b!r}"[:300], float("inf"))]


def compare(a: dict, b: dict) -> list[str]:
    """The differences between two snapshots, one line each, with the largest relative one."""
    differences = _differences("", a["runs"], b["runs"])
    lines = [f"{path.lstrip('.')}: {text}" for path, text, _ in differences]
    if differences:
        lines.append(f"{len(differences)} values differ; largest relative difference "
                     f"{max(rel for *_, rel in differences):.3g}")
    return lines


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, help="write the snapshot here")
    parser.add_argument("--compare", nargs=2, type=Path, metavar=("A", "B"))
    args = parser.parse_args()
    if args.compare:
        a, b = (json.loads(p.read_text()) for p in args.compare)
        differences = compare(a, b)
        print("\n".join(differences) or f"identical: {len(a['runs'])} procedures, "
              f"seed {a['seed']}, every measurement and fit equal")
        return 1 if differences else 0
    document = snapshot()
    text = json.dumps(document, indent=1, sort_keys=True)
    if args.out:
        args.out.write_text(text)
    else:
        print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
