"""Measurement limits, declarations and the procedure registry."""

import math

import pytest

from procedures.base import Measurement
from procedures.drive_check import DriveCheck
from procedures.registry import PROCEDURES, UnknownProcedureError, get_procedure


@pytest.mark.parametrize(("low", "high", "value", "passed"), [
    (None, None, 1e9, True), (0.0, None, 0.0, True), (0.0, None, -1e-12, False),
    (None, 1.0, 1.0, True), (None, 1.0, 1.0 + 1e-12, False), (0.0, 1.0, math.nan, False),
    (None, None, math.inf, False),
])
def test_limits_are_inclusive_and_reject_non_finite(low: float | None, high: float | None,
                                                    value: float, passed: bool) -> None:
    assert Measurement("x", "", low, high).passed(value) is passed


def test_declared_measurements_carry_units() -> None:
    for entry in PROCEDURES.values():
        names = [m.name for m in entry.load().measurements]
        assert len(names) == len(set(names)), entry.name
        assert entry.default_bench and entry.description
    assert DriveCheck.measurement("max_following_error_rad").unit == "rad"
    with pytest.raises(KeyError, match="'nope' is not declared"):
        DriveCheck.measurement("nope")


def test_registry_names_unknown_procedures() -> None:
    assert get_procedure("drive-check").load() is DriveCheck
    with pytest.raises(UnknownProcedureError, match="unknown procedure 'x' \\(one of drive-check"):
        get_procedure("x")
