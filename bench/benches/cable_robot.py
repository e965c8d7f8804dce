"""The `cable-robot` bench: the elastic mobile cable robot on six EPOS4 slider axes.

Nodes as shipped (bench/configs/cable-robot.toml): the slider of side i, cable anchor i1 on
node 2i-1 and pulley i2 on node 2i, named after the plant axes (slider11 ... slider32); the
CiA 404 in-line force sensor on node 10, reading the plant's "cable_force_n". The
motion-capture tracker is not a CAN node: an in-process simulated run hands the procedure a
`sim.plants.cable.tracker_source.SimulatedTracker` on the plant as node "tracker"
(`Simulation.served`).

[dut] (procedures.cable.dut.CableRobotDutDescription) is the nominal robot with its tolerances;
its geometry, springs and limits default [plant.robot], which the shipped config overrides with
the robot as built.

Seeds: the run's `sim.seed` and the seeds in [plant] (`seed`, `tracker.seed`) together seed
the plant's random streams, so the same config and `--seed` repeat a run exactly.
"""

from __future__ import annotations

import can

from bench.benches.registry import BenchDefinition, Simulation
from bench.benches.simulation import mixed_seed, simulated_bench
from bench.config import RunConfig
from procedures.base import NodeRole
from procedures.cable.dut import CableRobotDutDescription, plant_defaults
from sim.plants.cable.params import CablePlantParams
from sim.plants.cable.plant import CablePlant
from sim.plants.cable.tracker_source import SimulatedTracker

SENSORS = {"force_sensor": "cable_force_n"}
"""The plant sensor the in-line force sensor reads by default."""
TRACKER_NODE = "tracker"


def plant_params(plant: CablePlantParams, run_seed: int) -> CablePlantParams:
    """The [plant] parameters with the run's seed mixed into the plant's and tracker's."""
    tracker = plant.tracker.model_copy(update={"seed": mixed_seed(run_seed,
                                                                  plant.tracker.seed, 1)})
    return plant.model_copy(update={"seed": mixed_seed(run_seed, plant.seed, 0),
                                    "tracker": tracker})


def build_cable_robot(bus: can.BusABC, config: RunConfig, realtime: bool = False
                      ) -> Simulation:
    """The simulated cable robot behind `bus`: CablePlant ([plant],
    sim.plants.cable.params), the slider drives on its axes (slider11 ... slider32), the
    force sensor, and the motion-capture tracker served as node "tracker"."""
    assert isinstance(config.plant, CablePlantParams)
    params = plant_params(config.plant, config.sim.seed)
    plant = CablePlant(params)
    bench = simulated_bench(bus, config, plant, bench="cable-robot", default_sensors=SENSORS,
                            realtime=realtime)
    return Simulation(bench, {TRACKER_NODE: SimulatedTracker(plant, params.tracker)})


BENCH = BenchDefinition(
    name="cable-robot",
    description="elastic mobile cable robot: six EPOS4 slider axes, force sensor, tracker",
    plant_model=CablePlantParams,
    build_sim=build_cable_robot,
    served_roles={TRACKER_NODE: NodeRole.TRACKER},
    dut_model=CableRobotDutDescription,
    plant_defaults=plant_defaults,
)
