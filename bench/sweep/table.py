"""sweep.parquet: one row per point of a sweep, for pandas, polars, DuckDB or Arrow.

Columns, in this order:

- `key`, `seed`, `run_id`, `folder`, `outcome` (PASS, FAIL, ABORTED, or ERROR for a point
  that left no run), `reason` (the run's reason or the point's error);
- every swept parameter under its config key (`plant.spring_preload_rad`): numbers as
  float64, flags bool, strings as text, arrays and tables as their TOML literal;
- per measurement NAME: `NAME` (value), `NAME_low95` and `NAME_high95` (its 95 % interval,
  null without one) and `NAME_truth` (the simulated plant's truth of that name, null
  where the plant has none);
- `sim_truth`: the plant's whole truth as JSON text.

The schema metadata holds the sweep id, the procedure, the parameter keys and each
measurement's unit (`unit:NAME`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bench.sweep.design import Point
from bench.sweep.engine import PointResult
from bench.tomlwrite import literal

NO_RUN = "ERROR"
"""The outcome column of a point that left no run (bad input, a bug)."""


@dataclass(frozen=True)
class SweepRow:
    """One point as the table and the report see it."""

    point: Point
    result: PointResult

    @property
    def outcome(self) -> str:
        """PASS, FAIL, ABORTED, or ERROR when the point left no run."""
        if self.result.results is None:
            return NO_RUN
        return str(self.result.results.get("outcome", NO_RUN))

    @property
    def reason(self) -> str:
        """The run's reason, or the point's error."""
        if self.result.results is None:
            return self.result.error or ""
        return str(self.result.results.get("reason", ""))

    @property
    def run_id(self) -> str:
        """The run folder's name ("" without a run)."""
        return "" if self.result.folder is None else Path(self.result.folder).name

    def measurements(self) -> Mapping[str, Mapping[str, Any]]:
        """results.json's measurements (none without a run)."""
        return {} if self.result.results is None else self.result.results.get(
            "measurements", {})

    def truth(self) -> Mapping[str, Any]:
        """The plant's truth (empty without one)."""
        truth = None if self.result.results is None else self.result.results.get("sim_truth")
        return truth if isinstance(truth, Mapping) else {}

    def value(self, name: str) -> float:
        """Measurement `name` (NaN when not taken)."""
        return _number(self.measurements().get(name, {}).get("value"))

    def interval(self, name: str) -> tuple[float, float] | None:
        """Measurement `name`'s 95 % interval, None without one."""
        interval = self.measurements().get(name, {}).get("interval95")
        if not interval:
            return None
        return _number(interval[0]), _number(interval[1])

    def true_value(self, name: str) -> float | None:
        """The plant's truth named like measurement `name`, None where it has none."""
        value = self.truth().get(name)
        if isinstance(value, bool) or not isinstance(value, int | float):
            return None
        return float(value) if math.isfinite(value) else None


def _number(value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return math.nan
    return float(value)


def sweep_rows(points: Sequence[Point], results: Mapping[str, PointResult]) -> list[SweepRow]:
    """The points that have a result, in design order."""
    return [SweepRow(p, results[p.key]) for p in points if p.key in results]


def measurement_units(rows: Sequence[SweepRow]) -> dict[str, str]:
    """Every measurement any row has, in first-seen order, with its unit."""
    units: dict[str, str] = {}
    for row in rows:
        for name, m in row.measurements().items():
            units.setdefault(name, str(m.get("unit", "")))
    return units


def _parameter_column(values: list[object]) -> tuple[str, list[object]]:
    """A parameter's Arrow type name and values: float64, bool, string or TOML literal."""
    present = [v for v in values if v is not None]
    if present and all(isinstance(v, bool) for v in present):
        return "bool", values
    if present and all(isinstance(v, int | float) and not isinstance(v, bool) for v in present):
        return "float64", [None if v is None else float(v) for v in values]  # type: ignore[arg-type]
    if present and all(isinstance(v, str) for v in present):
        return "string", values
    return "string", [None if v is None else literal(v) for v in values]


def write_table(path: Path, rows: Sequence[SweepRow], parameter_keys: Sequence[str], *,
                sweep_id: str, procedure: str) -> Path:
    """Write sweep.parquet at `path` (atomically: a temporary file, then rename)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    columns: dict[str, pa.Array] = {
        "key": pa.array([r.point.key for r in rows], pa.string()),
        "seed": pa.array([r.point.seed for r in rows], pa.int64()),
        "run_id": pa.array([r.run_id for r in rows], pa.string()),
        "folder": pa.array([r.result.folder or "" for r in rows], pa.string()),
        "outcome": pa.array([r.outcome for r in rows], pa.string()),
        "reason": pa.array([r.reason for r in rows], pa.string()),
    }
    for key in parameter_keys:
        kind, values = _parameter_column([r.point.parameters.get(key) for r in rows])
        columns[key] = pa.array(values, getattr(pa, kind)())
    units = measurement_units(rows)
    for name in units:
        intervals = [r.interval(name) for r in rows]
        columns[name] = pa.array([r.value(name) for r in rows], pa.float64())
        columns[f"{name}_low95"] = pa.array([None if i is None else i[0] for i in intervals],
                                            pa.float64())
        columns[f"{name}_high95"] = pa.array([None if i is None else i[1] for i in intervals],
                                             pa.float64())
        columns[f"{name}_truth"] = pa.array([r.true_value(name) for r in rows], pa.float64())
    columns["sim_truth"] = pa.array(
        [json.dumps(r.truth(), allow_nan=False) if r.truth() else None for r in rows],
        pa.string())
    metadata = {"sweep_id": sweep_id, "procedure": procedure,
                "parameters": json.dumps(list(parameter_keys)),
                **{f"unit:{name}": unit for name, unit in units.items()}}
    table = pa.table(columns).replace_schema_metadata(metadata)
    temporary = path.with_name(f".{path.name}.tmp")
    pq.write_table(table, temporary)
    temporary.replace(path)
    return path
