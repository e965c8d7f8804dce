"""The spring calibration file and the planner parameters it gives.

spring-calibration writes `calibration.json` into its run folder:

    {"format": "stiffbench-cable-springs/1",
     "spring_rate_n_per_mm": [k1, k2, k3], "spring_rate_ci95_n_per_mm": [[lo, hi], ...],
     "rest_length_mm": [l01, l02, l03], "rest_length_ci95_mm": [[lo, hi], ...]}

Given as `calibration_file` to stiffness-modulation or circle-tracking, it replaces the
described spring rates and rest lengths ([dut]) of the planner's `CableRobotParams` (geometry
and limits stay as described); the planner, the command guard and the monitors then all use it.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from dataclasses import dataclass, replace
from pathlib import Path

from models.cable_robot import CableRobotParams
from procedures.cable.dut import CableRobotDutDescription
from protocols.errors import BadInputError

FORMAT = "stiffbench-cable-springs/1"
FILENAME = "calibration.json"

class CalibrationFileError(BadInputError):
    """A calibration file that cannot be read or holds no usable springs (before the bus)."""


Triple = tuple[float, float, float]
Interval = tuple[float, float]


def triple(values: Iterable[float]) -> Triple:
    """Three floats of `values`; ValueError when there are not three."""
    items = [float(v) for v in values]
    if len(items) != 3:
        raise ValueError(f"needs three values, got {len(items)}")
    return items[0], items[1], items[2]


def interval(values: Iterable[float]) -> Interval:
    """(low, high) of `values`; ValueError when there are not two."""
    items = [float(v) for v in values]
    if len(items) != 2:
        raise ValueError(f"an interval needs two values, got {len(items)}")
    return items[0], items[1]


@dataclass(frozen=True)
class CalibratedSprings:
    """Calibrated springs: rates (N/mm) and rest lengths (mm) with 95 % intervals."""

    spring_rate_n_per_mm: Triple
    spring_rate_ci95_n_per_mm: tuple[Interval, ...]
    rest_length_mm: Triple
    rest_length_ci95_mm: tuple[Interval, ...]

    def apply(self, params: CableRobotParams) -> CableRobotParams:
        """`params` with these spring rates and rest lengths (SI)."""
        k1, k2, k3 = self.spring_rate_n_per_mm
        l1, l2, l3 = self.rest_length_mm
        return replace(params, spring_rate_n_per_m=(k1 * 1e3, k2 * 1e3, k3 * 1e3),
                       rest_length_m=(l1 * 1e-3, l2 * 1e-3, l3 * 1e-3))

    def write(self, path: Path) -> None:
        """Write the calibration file (JSON)."""
        document = {"format": FORMAT,
                    "spring_rate_n_per_mm": list(self.spring_rate_n_per_mm),
                    "spring_rate_ci95_n_per_mm": [list(ci) for ci in
                                                  self.spring_rate_ci95_n_per_mm],
                    "rest_length_mm": list(self.rest_length_mm),
                    "rest_length_ci95_mm": [list(ci) for ci in self.rest_length_ci95_mm]}
        path.write_text(json.dumps(document, indent=2) + "\n", encoding="utf-8")

    @classmethod
    def read(cls, path: Path) -> CalibratedSprings:
        """Read a calibration file; CalibrationFileError naming the file when it is unusable."""
        try:
            document = json.loads(path.read_text(encoding="utf-8"))
            if document.get("format") != FORMAT:
                raise ValueError(f"format is not {FORMAT!r}")
            rates = [float(k) for k in document["spring_rate_n_per_mm"]]
            rest_lengths = [float(length) for length in document["rest_length_mm"]]
            rate_intervals = tuple(interval(ci) for ci in document["spring_rate_ci95_n_per_mm"])
            rest_intervals = tuple(interval(ci) for ci in document["rest_length_ci95_mm"])
        except (OSError, ValueError, KeyError, TypeError) as error:
            raise CalibrationFileError(f"calibration file '{path}': {error}") from None
        if len(rates) != 3 or len(rest_lengths) != 3 or min(rates) <= 0:
            raise CalibrationFileError(f"calibration file '{path}': needs three positive spring "
                                      "rates and three rest lengths")
        return cls(triple(rates), rate_intervals, triple(rest_lengths), rest_intervals)


def planner_params(described: CableRobotParams, calibration_file: Path | None
                   ) -> CableRobotParams:
    """The planner's robot: the described one, with the calibrated springs when a file is
    given."""
    if calibration_file is None:
        return described
    return CalibratedSprings.read(calibration_file).apply(described)


def extension_uncertainty_m(dut: CableRobotDutDescription, calibration_file: Path | None
                            ) -> float:
    """How far (m) a spring extension computed with the planner's robot may be off: the
    widest half interval of the calibrated rest lengths, or the description's rest-length
    tolerance without a calibration."""
    if calibration_file is None:
        return dut.rest_length_tolerance_m
    calibration = CalibratedSprings.read(calibration_file)
    return 1e-3 * max(0.5 * (high - low) for low, high in calibration.rest_length_ci95_mm)
