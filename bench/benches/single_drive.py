"""The `single-drive` bench: EPOS4 drives (node 1 as shipped) on free motors with friction."""

from __future__ import annotations

import math

from pydantic import Field

from bench.benches.devices import build_single_drive
from bench.benches.registry import BenchDefinition
from bench.config import StrictModel
from sim.plants.free_motor import FreeMotorParams

_DEFAULTS = FreeMotorParams()


class SingleDrivePlant(StrictModel):
    """[plant] of single-drive: each drive's motor shaft (SI, the same for every motor)."""

    inertia_kg_m2: float = Field(_DEFAULTS.inertia_kg_m2, gt=0)
    viscous_nm_s_per_rad: float = Field(_DEFAULTS.viscous_nm_s_per_rad, ge=0)
    coulomb_nm: float = Field(_DEFAULTS.coulomb_nm, ge=0)
    stop_low_rad: float = Field(-math.inf, allow_inf_nan=True)
    """Hard stops of the shaft (rad); -inf/inf for none."""
    stop_high_rad: float = Field(math.inf, allow_inf_nan=True)


BENCH = BenchDefinition(
    name="single-drive",
    description="one EPOS4 drive (node 1) on a free motor with inertia and friction",
    plant_model=SingleDrivePlant,
    build_sim=build_single_drive,
)
