"""Measurement limits from config, per procedure and per device under test.

    [limits]                                 # for every DUT
    max_following_error_rad = { high = 0.04 }
    [limits.vsa-datasheet]                   # only when that procedure runs
    sigma_max = { low = 7000.0, high = 9000.0 }
    [limits.dut."VSA-007"]                   # only for DUT VSA-007 (same structure inside)
    sigma_max = { low = 7500.0 }

An override replaces both limits of a measurement (a side it leaves out has no limit). The
most specific one applies: DUT and procedure, DUT, procedure, then [limits]. Keys are checked
like every other config key: a name that is no measurement of the procedure it applies to, a
limit that is not a finite number, or low above high, is a one-line error.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

from bench.config import ConfigError
from procedures.base import Measurement
from procedures.registry import PROCEDURES

DUT_KEY = "dut"


@dataclass(frozen=True)
class AppliedLimit:
    """A declared measurement with the limits that apply to this run, and where they came
    from ("procedure" or the config table that set them)."""

    measurement: Measurement
    source: str


def _limit(value: object, key: str) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ConfigError(f"'{key}' = {value!r}: must be a finite number")
    return float(value)


def _override(declared: Measurement, table: object, key: str) -> Measurement:
    """`declared` with the limits of `table` ({low = .., high = ..})."""
    if not isinstance(table, Mapping):
        raise ConfigError(f"'{key}' = {table!r}: must be a table {{ low = .., high = .. }}")
    unknown = sorted(set(table) - {"low", "high"})
    if unknown:
        raise ConfigError(f"unknown key '{key}.{unknown[0]}' (limits take low and high)")
    low, high = _limit(table.get("low"), f"{key}.low"), _limit(table.get("high"), f"{key}.high")
    if low is not None and high is not None and low > high:
        raise ConfigError(f"'{key}': low {low:g} is above high {high:g}")
    return replace(declared, low=low, high=high)


def _measurements_of(procedure: str) -> dict[str, Measurement]:
    return {m.name: m for m in PROCEDURES[procedure].load().measurements}


def _level(table: Mapping[str, Any], prefix: str, procedure: str,
           declared: Mapping[str, Measurement]) -> list[tuple[str, str, object]]:
    """(measurement, source, override) of one level ([limits] or [limits.dut.X]), the
    procedure-qualified ones last so that they win; other procedures' tables are checked."""
    plain, qualified = [], []
    for name, value in table.items():
        if name in PROCEDURES:
            own = declared if name == procedure else _measurements_of(name)
            if not isinstance(value, Mapping):
                raise ConfigError(f"'{prefix}.{name}' = {value!r}: must be a table")
            for measurement, limits in value.items():
                _check_name(measurement, own, f"{prefix}.{name}", name)
                _override(own[measurement], limits, f"{prefix}.{name}.{measurement}")
                if name == procedure:
                    qualified.append((measurement, f"config [{prefix}.{name}]", limits))
        else:
            _check_name(name, declared, prefix, procedure)
            plain.append((name, f"config [{prefix}]", value))
    return plain + qualified


def _check_name(name: str, declared: Mapping[str, Measurement], prefix: str,
                procedure: str) -> None:
    if name not in declared:
        raise ConfigError(f"unknown key '{prefix}.{name}': no measurement of {procedure} "
                          f"(measurements: {', '.join(declared)})")


def applied_limits(limits: Mapping[str, Any], procedure: str,
                   measurements: tuple[Measurement, ...], dut: str) -> dict[str, AppliedLimit]:
    """The limits of every measurement of `procedure` for DUT `dut` under config `limits`."""
    declared = {m.name: m for m in measurements}
    applied = {m.name: AppliedLimit(m, "procedure") for m in measurements}
    general = {k: v for k, v in limits.items() if k != DUT_KEY}
    levels = _level(general, "limits", procedure, declared)
    per_dut = limits.get(DUT_KEY, {})
    if not isinstance(per_dut, Mapping):
        raise ConfigError(f"'limits.dut' = {per_dut!r}: must be a table of [limits.dut.SERIAL]")
    for serial, table in per_dut.items():
        if not isinstance(table, Mapping):
            raise ConfigError(f"'limits.dut.{serial}' = {table!r}: must be a table")
        level = _level(table, f"limits.dut.{serial}", procedure, declared)
        if serial == dut:
            levels += level
    for name, source, table in levels:
        key = source.removeprefix("config [").removesuffix("]") + f".{name}"
        applied[name] = AppliedLimit(_override(declared[name], table, key), source)
    return applied
