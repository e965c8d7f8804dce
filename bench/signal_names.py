"""What a signal's name says: its unit (the suffix), the device it belongs to (a node-name
prefix) and a description, for the self-describing signal table and the viewer's blueprint."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

UNIT_SUFFIXES: tuple[tuple[str, str], ...] = (
    ("_nm_per_rad", "N m/rad"), ("_rad_s2", "rad/s^2"), ("_rad_s", "rad/s"),
    ("_m_s", "m/s"), ("_s_per_wall_s", "s/s"), ("_permille", "‰"), ("_us", "µs"),
    ("_rad", "rad"), ("_nm", "N m"), ("_mm", "mm"),
    ("_m", "m"), ("_n", "N"), ("_s", "s"),
)
"""Name suffix -> unit, longest first (SI, the unit in the name as the style asks)."""
BENCH_DEVICE = "bench"
"""The device of a signal that belongs to no node (a computed or procedure signal)."""


@dataclass(frozen=True)
class SignalInfo:
    """A signal's unit ("" for a count, flag or state), device and description."""

    name: str
    unit: str
    device: str
    description: str


def unit_of(name: str) -> str:
    """The unit a signal's name ends in, "" when it ends in none."""
    for suffix, unit in UNIT_SUFFIXES:
        if name.endswith(suffix):
            return unit
    return ""


def describe(name: str, devices: Iterable[str]) -> SignalInfo:
    """Unit, device (the longest node name the signal starts with) and a description."""
    unit = unit_of(name)
    device = max((d for d in devices if name == d or name.startswith(d + "_")), key=len,
                 default=BENCH_DEVICE)
    stem = name
    for suffix, suffix_unit in UNIT_SUFFIXES:
        if suffix_unit == unit and unit and name.endswith(suffix):
            stem = name[: -len(suffix)]
            break
    words = stem.removeprefix(device).strip("_").replace("_", " ") if device != BENCH_DEVICE \
        else stem.replace("_", " ")
    subject = words if device == BENCH_DEVICE else f"{device} {words}".strip()
    return SignalInfo(name, unit, device, subject + (f" ({unit})" if unit else ""))
