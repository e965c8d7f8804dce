"""Every 95 % interval vsa-datasheet and spring-calibration report holds the plant's truth in
at least 90 % of 30 seeds (issue 11, acceptance 3; benchmarks/interval_coverage.py gives the
40-seed figures for docs/benchmarks.md).

Slow: 30 whole runs of each at the shortest schedule that measures every interval (its
SCHEDULES), about 20-40 min per procedure on 2 loaded cores.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from benchmarks.interval_coverage import coverage

SEEDS = range(30)
MIN_COVERAGE = 0.9


@pytest.mark.slow
@pytest.mark.parametrize("procedure", ["spring-calibration", "vsa-datasheet"])
def test_every_interval_covers_the_truth_in_most_seeds(
        procedure: str, tmp_path: Path, record_property: Callable[[str, object], None]) -> None:
    fractions, half_widths, outcomes = coverage(procedure, SEEDS, tmp_path)
    record_property("coverage", fractions)
    record_property("median_relative_half_width", half_widths)
    record_property("outcomes", {outcome: outcomes.count(outcome) for outcome in set(outcomes)})
    assert len(outcomes) == len(SEEDS) and "ABORTED" not in outcomes, outcomes
    assert fractions and min(fractions.values()) >= MIN_COVERAGE, fractions
