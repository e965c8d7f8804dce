"""Coverage of the 95 % intervals: over the seeds of a simulated sweep, how often did each
measurement's interval hold the plant's truth of the same name?

An honest 95 % interval covers the truth in about 95 % of seeds. With n seeds the observed
rate k/n is itself uncertain: its Clopper-Pearson (exact binomial) 95 % interval says which
rates the seeds cannot tell from the observed one. A rate whose interval lies wholly below
0.95 means the intervals are too narrow (or biased); wholly above, they are wider than they
need be. Points are grouped by their swept parameters, so a grid x seeds sweep gets one
coverage per grid point. Only runs that finished (PASS or FAIL) count: an aborted run's
figures are not the procedure's answer.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from bench.sweep.table import SweepRow, measurement_units
from bench.tomlwrite import literal

NOMINAL = 0.95
"""The coverage a 95 % interval should have."""
ACCEPTABLE = 0.90
"""The lowest observed coverage the project accepts for a 95 % interval."""
FINISHED = ("PASS", "FAIL")


@dataclass(frozen=True)
class Coverage:
    """One measurement's coverage in one group of points (same swept parameters)."""

    group: str
    """The group's swept parameters as `key=value, ...` ("" when only seeds vary)."""
    name: str
    unit: str
    seeds: int
    """Points with a value, an interval and a truth."""
    covered: int
    low: float
    """Clopper-Pearson 95 % interval of the coverage rate."""
    high: float

    @property
    def rate(self) -> float:
        """Observed coverage (0..1)."""
        return self.covered / self.seeds

    @property
    def verdict(self) -> str:
        """What the seeds say of the interval: consistent with 95 %, too narrow, too wide."""
        if self.high < NOMINAL:
            return "too narrow (covers less than 95 %)"
        if self.low > NOMINAL:
            return "wider than needed (covers more than 95 %)"
        return "consistent with 95 %"

    @property
    def acceptable(self) -> bool:
        """Covers the truth in at least 90 % of the seeds."""
        return self.rate >= ACCEPTABLE


def clopper_pearson(covered: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """The exact binomial interval of a rate `covered`/`n` at `level`."""
    from scipy.stats import beta

    tail = (1.0 - level) / 2.0
    low = 0.0 if covered == 0 else float(beta.ppf(tail, covered, n - covered + 1))
    high = 1.0 if covered == n else float(beta.ppf(1.0 - tail, covered + 1, n - covered))
    return low, high


def group_label(row: SweepRow) -> str:
    """The row's swept parameters as text ("" when only the seed varies)."""
    return ", ".join(f"{k}={literal(v)}" for k, v in row.point.parameters.items())


def coverage(rows: Sequence[SweepRow]) -> list[Coverage]:
    """Every (group, measurement) with an interval and a truth in at least one seed."""
    finished = [r for r in rows if r.outcome in FINISHED]
    units = measurement_units(finished)
    groups: dict[str, list[SweepRow]] = {}
    for row in finished:
        groups.setdefault(group_label(row), []).append(row)
    found = []
    for label, members in groups.items():
        for name, unit in units.items():
            hits = []
            for row in members:
                interval, truth = row.interval(name), row.true_value(name)
                if interval is not None and truth is not None:
                    hits.append(interval[0] <= truth <= interval[1])
            if hits:
                low, high = clopper_pearson(sum(hits), len(hits))
                found.append(Coverage(label, name, unit, len(hits), sum(hits), low, high))
    return found
