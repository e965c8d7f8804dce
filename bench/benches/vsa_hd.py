"""The `vsa-hd` bench: the VSA-HD variable stiffness actuator on two EPOS4 drives.

Nodes as shipped (bench/configs/vsa-hd.toml): node 1 drives motor q1 (plant axis "motor1",
moves the link), node 2 motor q2 (axis "motor2", sets the stiffness preset), both at the motor
shafts before the 1.6:1 first stage; node 3 is the CiA 406 output-shaft encoder reading the
plant's "output_angle_rad" (HEDS-5540 behind its 100:1 gear: 200,000 counts per link turn, so
the node counts 200,000 per revolution of the link); node 4 is the CiA 404 measuring
amplifier of the clamp fixture's torque sensor (plant "link_torque_nm", REAL32 in N m). The
drives run in CST under the master's 1 kHz position loop (procedures/vsa/position_loop.py).

[dut] (procedures.vsa.dut.VsaDutDescription) is the actuator as described: gear ratios, springs
and rated preset, spring rating, motors, test load; every one of its keys is also a [plant] key
and defaults it, so the simulated plant is the described actuator unless [plant] says otherwise.

Seeds: the run's `sim.seed` and [plant] `seed` together seed the plant's sensor noise.
"""

from __future__ import annotations

import math

import can

from bench.benches.registry import BenchDefinition, Simulation
from bench.benches.simulation import mixed_seed, simulated_bench
from bench.config import RunConfig
from procedures.vsa.dut import VsaDutDescription, plant_defaults
from sim.plants.vsa.params import VsaPlantParams
from sim.plants.vsa.plant import AXES, VsaPlant

SENSORS = {"encoder": "output_angle_rad", "force_sensor": "link_torque_nm"}
"""The plant sensors the output encoder and the clamp's torque amplifier read by default."""


def plant_params(plant: VsaPlantParams, run_seed: int) -> VsaPlantParams:
    """The [plant] parameters with the run's seed mixed into the plant's noise seed."""
    return plant.model_copy(update={"seed": mixed_seed(run_seed, plant.seed)})


def drive_torque_limits(config: RunConfig) -> tuple[float, float]:
    """The torque limits (N m) the master writes to the drives of motor 1 and motor 2
    (0x6072, from the run's [nodes]); infinite for a node without one."""
    limits = [getattr(config.nodes.get(axis), "max_torque_nm", math.inf) for axis in AXES]
    return float(limits[0]), float(limits[1])


def build_vsa_hd(bus: can.BusABC, config: RunConfig, realtime: bool = False) -> Simulation:
    """The simulated VSA-HD behind `bus`: VsaPlant ([plant], sim.plants.vsa.params), the
    drives on its axes "motor1" and "motor2", the output encoder and the clamp sensor."""
    assert isinstance(config.plant, VsaPlantParams)
    plant = VsaPlant(plant_params(config.plant, config.sim.seed), drive_torque_limits(config))
    power_on = dict(zip(plant.axes, config.plant.power_on_positions_rad, strict=True))
    return Simulation(simulated_bench(bus, config, plant, bench="vsa-hd",
                                      default_sensors=SENSORS, realtime=realtime,
                                      power_on_positions_rad=power_on))


BENCH = BenchDefinition(
    name="vsa-hd",
    description="VSA-HD variable stiffness actuator: two EPOS4 (q1 link, q2 preset), "
                "output encoder, clamp torque sensor",
    plant_model=VsaPlantParams,
    build_sim=build_vsa_hd,
    dut_model=VsaDutDescription,
    plant_defaults=plant_defaults,
)
