"""The `single-drive` bench: EPOS4 drives (node 1 as shipped) on free motors with friction.

One free motor per drive node, named after the node; an encoder node reads the first
motor's angle and a force-sensor node "force_n" unless their config names a sensor.
"""

from __future__ import annotations

import math
from dataclasses import fields
from typing import Self

import can
from pydantic import Field, model_validator

from bench.benches.registry import BenchDefinition, Simulation
from bench.benches.simulation import simulated_bench
from bench.config import ConfigError, RunConfig, StrictModel
from bench.node_kinds import NODE_KINDS
from sim.plants.free_motor import FreeMotorParams, FreeMotorPlant

_DEFAULTS = FreeMotorParams()


class SingleDrivePlant(StrictModel):
    """[plant] of single-drive: each drive's motor shaft (SI, the same for every motor)."""

    inertia_kg_m2: float = Field(_DEFAULTS.inertia_kg_m2, gt=0)
    viscous_nm_s_per_rad: float = Field(_DEFAULTS.viscous_nm_s_per_rad, ge=0)
    coulomb_nm: float = Field(_DEFAULTS.coulomb_nm, ge=0)
    stop_low_rad: float = Field(-math.inf, allow_inf_nan=True)
    """Hard stops of the shaft (rad); -inf/inf for none."""
    stop_high_rad: float = Field(math.inf, allow_inf_nan=True)
    power_on_position_rad: float = Field(0.0, ge=-1e6, le=1e6)
    """The position actual (rad) every drive shows at power-up: a drive that does not power
    up at zero (an absolute encoder, or a drive left where a previous session put it)."""

    @model_validator(mode="after")
    def _stops_ordered(self) -> Self:
        if not self.stop_low_rad < self.stop_high_rad:
            raise ValueError(f"stop_low_rad {self.stop_low_rad} must be below stop_high_rad "
                             f"{self.stop_high_rad}")
        return self


def free_motor_params(plant: SingleDrivePlant) -> FreeMotorParams:
    """FreeMotorParams from the [plant] section (every field of it)."""
    return FreeMotorParams(**{f.name: getattr(plant, f.name) for f in fields(FreeMotorParams)})


def build_single_drive(bus: can.BusABC, config: RunConfig, realtime: bool = False
                       ) -> Simulation:
    """One free motor per drive node ([plant] is the same for every motor), behind `bus`."""
    axes = [name for name, node in config.nodes.items() if NODE_KINDS[node.kind].is_drive]
    if not axes:
        raise ConfigError("the single-drive bench needs at least one drive node in [nodes]")
    assert isinstance(config.plant, SingleDrivePlant)
    params = free_motor_params(config.plant)
    plant = FreeMotorPlant([params] * len(axes), axes)
    sensors = {"encoder": f"{axes[0]}_angle_rad", "force_sensor": "force_n"}
    power_on = dict.fromkeys(axes, config.plant.power_on_position_rad)
    return Simulation(simulated_bench(bus, config, plant, bench="single-drive",
                                      default_sensors=sensors, realtime=realtime,
                                      power_on_positions_rad=power_on))


BENCH = BenchDefinition(
    name="single-drive",
    description="one EPOS4 drive (node 1) on a free motor with inertia and friction",
    plant_model=SingleDrivePlant,
    build_sim=build_single_drive,
)
