"""The `cable-robot` bench: the elastic mobile cable robot on six EPOS4 slider axes.

Nodes as shipped (bench/configs/cable-robot.toml): the slider of side i, cable anchor i1 on
node 2i-1 and pulley i2 on node 2i, named after the plant axes (slider11 ... slider32); the
CiA 404 in-line force sensor on node 10, reading the plant's "cable_force_n". The
motion-capture tracker is not a CAN node: an in-process simulated run hands the procedure a
`sim.plants.cable.tracker_source.SimulatedTracker` on the plant as node "tracker" (`sim_sources`).

Seeds: the run's `sim.seed` and the seeds in [plant] (`seed`, `tracker.seed`) together seed
the plant's random streams, so the same config and `--seed` repeat a run exactly.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import can
import numpy as np

from bench.benches.registry import BenchDefinition, SimulatedBench
from protocols.od import EPOS4_EDS_PATH
from sim.epos.drive import VirtualEpos4
from sim.faults import FaultInjection
from sim.plants.cable.params import CablePlantParams
from sim.plants.cable.plant import CablePlant
from sim.plants.cable.tracker_source import SimulatedTracker
from sim.sensors import ForceSensorNode
from sim.simbench import SimBench
from sim.virtual_device import VirtualDevice

FORCE_SENSOR_SENSOR = "cable_force_n"


def _mixed_seed(*seeds: int) -> int:
    """One 32-bit seed from several (numpy SeedSequence entropy)."""
    return int(np.random.SeedSequence(list(seeds)).generate_state(1)[0])


def plant_params(plant: CablePlantParams, run_seed: int) -> CablePlantParams:
    """The [plant] parameters with the run's seed mixed into the plant's and tracker's."""
    tracker = plant.tracker.model_copy(update={"seed": _mixed_seed(run_seed,
                                                                   plant.tracker.seed, 1)})
    return plant.model_copy(update={"seed": _mixed_seed(run_seed, plant.seed, 0),
                                    "tracker": tracker})


def _device(name: str, node: Any, shaft_inertia_kg_m2: float) -> VirtualDevice:
    """The virtual device of [nodes.NAME]: a slider drive on plant axis NAME or the sensor."""
    options = {"od_path": node.od_file} if node.od_file else {}
    if node.kind == "slider":
        return VirtualEpos4(node.node_id, name, od_path=node.od_file or EPOS4_EDS_PATH,
                            increments_per_rev=node.increments_per_rev,
                            rated_torque_uNm=node.rated_torque_micro_nm,
                            nominal_inertia_kg_m2=shaft_inertia_kg_m2)
    if node.kind == "force_sensor":
        return ForceSensorNode(node.node_id, node.sensor or FORCE_SENSOR_SENSOR,
                               integer=node.integer, **options)
    raise ValueError(f"node {name!r}: the cable-robot bench has no {node.kind!r} device")


def build_cable_robot(bus: can.BusABC, config: Any, realtime: bool = False) -> SimBench:
    """The simulated cable robot behind `bus`: CablePlant, six slider drives, force sensor.

    config: the run configuration; read are bench.cycle_period_s (s) and bench.substeps,
    every [nodes.NAME] (kind "slider": node_id, od_file, increments_per_rev,
    rated_torque_micro_nm, driving plant axis NAME; kind "force_sensor": node_id, od_file,
    sensor, integer), [plant] (sim.plants.cable.params.CablePlantParams), sim.seed and
    sim.faults (kind, node_id, at_s, emcy_code).
    """
    plant = CablePlant(plant_params(config.plant, config.sim.seed))
    inertia = float(plant.truth()["shaft_inertia_kg_m2"])
    nodes: Mapping[str, Any] = config.nodes
    devices = [_device(name, node, inertia) for name, node in nodes.items()]
    faults = [FaultInjection(f.kind, f.node_id, f.at_s, f.emcy_code) for f in config.sim.faults]
    return SimBench(bus, devices, plant, substeps=config.bench.substeps,
                    default_cycle_period_s=config.bench.cycle_period_s, realtime=realtime,
                    faults=faults)


def tracker_source(sim: SimulatedBench) -> dict[str, object]:
    """The simulated motion-capture tracker on the plant's end-effector, as node "tracker"."""
    plant = sim.plant
    return {"tracker": SimulatedTracker(plant, plant.params.tracker)}


BENCH = BenchDefinition(
    name="cable-robot",
    description="elastic mobile cable robot: six EPOS4 slider axes, force sensor, tracker",
    plant_model=CablePlantParams,
    build_sim=build_cable_robot,
    sim_sources=tracker_source,
)
