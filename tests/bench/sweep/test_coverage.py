"""Coverage of 95 % intervals over seeds, sweep.parquet and the sweep report, on made-up
points (no runs)."""

from __future__ import annotations

import json
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from bench.sweep.coverage import clopper_pearson, coverage
from bench.sweep.design import Point
from bench.sweep.engine import PointResult
from bench.sweep.report import render_page
from bench.sweep.table import SweepRow, write_table


def _row(seed: int, value: float, half: float, truth: float, *, outcome: str = "PASS",
         parameters: dict[str, object] | None = None) -> SweepRow:
    parameters = parameters or {}
    results = {"outcome": outcome, "reason": "",
               "measurements": {"rate": {"value": value, "unit": "N/mm",
                                         "interval95": [value - half, value + half]},
                                "flag": {"value": 1.0, "unit": ""}},
               "sim_truth": {"rate": truth, "spring": {"a": 1}}}
    point = Point(tuple(f"{k}={v}" for k, v in parameters.items()), seed, parameters)
    return SweepRow(point, PointResult(point.key, seed, parameters, 0, f"/runs/r{seed}",
                                       results))


def test_clopper_pearson_matches_the_exact_binomial_interval() -> None:
    low, high = clopper_pearson(38, 40)
    assert low == pytest.approx(0.8308, abs=1e-4) and high == pytest.approx(0.9939, abs=1e-4)
    assert clopper_pearson(40, 40)[1] == 1.0 and clopper_pearson(0, 40)[0] == 0.0


def test_coverage_counts_the_seeds_whose_interval_holds_the_truth_per_group() -> None:
    rows = [_row(s, 1.0 + 0.01 * s, 0.05, 1.0, parameters={"plant.k": 1}) for s in range(10)]
    rows += [_row(s, 2.0, 0.001, 2.1, parameters={"plant.k": 2}) for s in range(10)]
    rows.append(_row(99, 5.0, 0.001, 1.0, outcome="ABORTED", parameters={"plant.k": 1}))
    found = {c.group: c for c in coverage(rows)}
    assert set(found) == {"plant.k=1", "plant.k=2"}  # "flag" has neither interval nor truth
    good, bad = found["plant.k=1"], found["plant.k=2"]
    assert (good.name, good.seeds, good.covered) == ("rate", 10, 6)  # 1.00..1.05 cover 1.0
    assert good.verdict == "too narrow (covers less than 95 %)" and not good.acceptable
    assert (bad.seeds, bad.covered, bad.rate) == (10, 0, 0.0)  # the aborted run not counted


def test_the_table_has_a_row_per_point_with_parameters_intervals_and_truth(
        tmp_path: Path) -> None:
    rows = [_row(s, 1.0, 0.1, 1.05, parameters={"plant.k": 0.5 * s, "plant.kind": "sinh"})
            for s in range(3)]
    path = write_table(tmp_path / "sweep.parquet", rows, ["plant.k", "plant.kind"],
                       sweep_id="s", procedure="p")
    table = pq.read_table(path)
    assert table.num_rows == 3
    assert table.column("plant.k").to_pylist() == [0.0, 0.5, 1.0]
    assert table.column("plant.kind").to_pylist() == ["sinh"] * 3
    assert table.column("rate_low95").to_pylist() == [0.9] * 3
    assert table.column("rate_truth").to_pylist() == [1.05] * 3
    assert table.column("flag_truth").to_pylist() == [None] * 3
    assert json.loads(table.column("sim_truth")[0].as_py())["spring"] == {"a": 1}
    assert table.schema.metadata[b"unit:rate"] == b"N/mm"
    page = render_page(sweep_id="s", procedure="p", summary=[("points", "3")], rows=rows,
                       parameter_keys=["plant.k"], found=coverage(rows))
    assert "Coverage of the 95 % intervals" in page and "rate against plant.k" in page
    seeds_only = [_row(s, 1.0 + 0.01 * s, 0.1, 1.05) for s in range(5)]
    page = render_page(sweep_id="s", procedure="p", summary=[], rows=seeds_only,
                       parameter_keys=[], found=coverage(seeds_only))
    assert "rate over 5 seeds" in page
