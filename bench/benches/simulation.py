"""What every simulated bench shares: its virtual devices built from the node-kind registry,
the injected faults, and the SimBench that runs them with the plant."""

from __future__ import annotations

from collections.abc import Mapping

import can
import numpy as np

from bench.config import ConfigError, RunConfig
from bench.node_kinds import NODE_KINDS, SimulatedHardware
from sim.plant import Plant
from sim.simbench import SimBench


def mixed_seed(*seeds: int) -> int:
    """One 32-bit seed from several (numpy SeedSequence entropy), e.g. a run's and a plant's."""
    return int(np.random.SeedSequence(list(seeds)).generate_state(1)[0])


def simulated_bench(bus: can.BusABC, config: RunConfig, plant: Plant, *, bench: str,
                    default_sensors: Mapping[str, str], realtime: bool,
                    power_on_positions_rad: Mapping[str, float] | None = None) -> SimBench:
    """The virtual device of every [nodes.NAME] (the kind's factory in NODE_KINDS) on `plant`,
    with the faults of [sim], behind `bus`.

    Read are bench.cycle_period_s (s, the period until a device is told one),
    bench.substeps, every [nodes.NAME] and sim.faults; `default_sensors` names, per node
    kind, the plant sensor a sensor node reads when its config names none. A node the plant
    cannot serve (no axis or sensor of that name) is a ConfigError naming it.
    `power_on_positions_rad` gives, by plant axis, the position actual (rad) its drive shows
    at power-up (0 where absent: an incremental encoder).
    """
    hardware = SimulatedHardware(bench, plant, default_sensors, power_on_positions_rad or {})
    devices = [NODE_KINDS[node.kind].device(name, node, hardware)
               for name, node in config.nodes.items()]
    faults = [fault.injection() for fault in config.sim.faults]
    try:
        return SimBench(bus, devices, plant, substeps=config.bench.substeps,
                        default_cycle_period_s=config.bench.cycle_period_s, realtime=realtime,
                        faults=faults)
    except ValueError as error:  # a plant fault this plant does not have
        raise ConfigError(f"'sim.faults': {error}") from None
