"""The `vsa-hd` bench: the VSA-HD variable stiffness actuator on two EPOS4 drives.

Nodes as shipped (bench/configs/vsa-hd.toml): node 1 drives motor q1 (plant axis "motor1",
moves the link), node 2 motor q2 (axis "motor2", sets the stiffness preset), both at the motor
shafts before the 1.6:1 first stage; node 3 is the CiA 406 output-shaft encoder reading the
plant's "output_angle_rad" (HEDS-5540 behind its 100:1 gear: 200,000 counts per link turn, so
the node counts 200,000 per revolution of the link); node 4 is the CiA 404 measuring
amplifier of the clamp fixture's torque sensor (plant "link_torque_nm", REAL32 in N m). The
drives run in CST under the master's 1 kHz position loop (procedures/vsa/position_loop.py).

Seeds: the run's `sim.seed` and [plant] `seed` together seed the plant's sensor noise.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import can
import numpy as np

from bench.benches.registry import BenchDefinition
from protocols.od import EPOS4_EDS_PATH
from sim.epos.drive import VirtualEpos4
from sim.faults import FaultInjection
from sim.plants.vsa.params import VsaPlantParams
from sim.plants.vsa.plant import VsaPlant
from sim.sensors import EncoderNode, ForceSensorNode
from sim.simbench import SimBench
from sim.virtual_device import VirtualDevice

OUTPUT_SENSOR = "output_angle_rad"
CLAMP_SENSOR = "link_torque_nm"


def plant_params(plant: VsaPlantParams, run_seed: int) -> VsaPlantParams:
    """The [plant] parameters with the run's seed mixed into the plant's noise seed."""
    seed = int(np.random.SeedSequence([run_seed, plant.seed]).generate_state(1)[0])
    return plant.model_copy(update={"seed": seed})


def _device(name: str, node: Any, plant: VsaPlantParams) -> VirtualDevice:
    """The virtual device of [nodes.NAME]: a drive on plant axis NAME, encoder or clamp."""
    if node.kind == "epos4":
        motor = getattr(plant, name, None)
        if motor is None:
            raise ValueError(f"node {name!r}: the VSA-HD plant has no axis {name!r}")
        return VirtualEpos4(node.node_id, name, od_path=node.od_file or EPOS4_EDS_PATH,
                            increments_per_rev=node.increments_per_rev,
                            rated_torque_uNm=node.rated_torque_micro_nm,
                            nominal_inertia_kg_m2=motor.rotor_inertia_kg_m2)
    options = {"od_path": node.od_file} if node.od_file else {}
    if node.kind == "encoder":
        return EncoderNode(node.node_id, node.sensor or OUTPUT_SENSOR,
                           counts_per_rev=node.counts_per_rev, signed=node.signed, **options)
    if node.kind == "force_sensor":
        return ForceSensorNode(node.node_id, node.sensor or CLAMP_SENSOR, integer=node.integer,
                               **options)
    raise ValueError(f"node {name!r}: the vsa-hd bench has no {node.kind!r} device")


def build_vsa_hd(bus: can.BusABC, config: Any, realtime: bool = False) -> SimBench:
    """The simulated VSA-HD behind `bus`: VsaPlant, two EPOS4 drives, the output encoder.

    config: the run configuration; read are bench.cycle_period_s (s) and bench.substeps,
    every [nodes.NAME] (kind "epos4": node_id, od_file, increments_per_rev,
    rated_torque_micro_nm, driving plant axis NAME, "motor1" or "motor2"; kind "encoder":
    node_id, od_file, counts_per_rev, sensor, signed; kind "force_sensor": node_id, od_file,
    sensor, integer), [plant]
    (sim.plants.vsa.params.VsaPlantParams), sim.seed and sim.faults (kind, node_id, at_s,
    emcy_code).
    """
    params = plant_params(config.plant, config.sim.seed)
    nodes: Mapping[str, Any] = config.nodes
    devices = [_device(name, node, params) for name, node in nodes.items()]
    faults = [FaultInjection(f.kind, f.node_id, f.at_s, f.emcy_code) for f in config.sim.faults]
    return SimBench(bus, devices, VsaPlant(params), substeps=config.bench.substeps,
                    default_cycle_period_s=config.bench.cycle_period_s, realtime=realtime,
                    faults=faults)


BENCH = BenchDefinition(
    name="vsa-hd",
    description="VSA-HD variable stiffness actuator: two EPOS4 (q1 link, q2 preset), "
                "output encoder, clamp torque sensor",
    plant_model=VsaPlantParams,
    build_sim=build_vsa_hd,
)
