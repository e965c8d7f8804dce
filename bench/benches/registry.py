"""Benches by name: what the runtime needs to validate [plant] and to simulate a bench.

Like python-can's backends, a bench is registered by name with the import path of its
definition, so the CLI imports only the bench a run uses. A bench NAME also ships its default
config as bench/benches/configs/NAME.toml ([bench], [nodes.*], [plant]); see
docs/architecture.md.
"""

from __future__ import annotations

import importlib
import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Protocol

import can
from pydantic import BaseModel

from bench.config import ConfigError, NoDeviceDescription, PlantDefaults, RunConfig
from procedures.base import NodeRole
from sim.plant import Plant

BENCHES: dict[str, str] = {
    "single-drive": "bench.benches.single_drive:BENCH",
    "vsa-hd": "bench.benches.vsa_hd:BENCH",
    "cable-robot": "bench.benches.cable_robot:BENCH",
}
"""Bench name -> "module:attribute" of its BenchDefinition."""


class SimulatedBench(Protocol):
    """The runtime's view of sim.simbench.SimBench: virtual devices and their plant."""

    plant: Plant

    def poll(self) -> int:
        """Handle every pending frame without blocking; returns how many."""
        ...

    def serve(self, stop: threading.Event) -> None:
        """Handle frames until `stop` is set."""
        ...


@dataclass(frozen=True)
class Simulation:
    """A bench simulated for a run: its virtual devices and plant, and the non-CAN sources
    it serves to an in-process run by node name (e.g. a motion-capture tracker)."""

    bench: SimulatedBench
    served: Mapping[str, object] = field(default_factory=dict)


SimFactory = Callable[[can.BusABC, RunConfig, bool], Simulation]
"""Builds a bench's virtual devices and plant on a bus: (bus, config, realtime) -> bench.
Raises ConfigError when the config asks for what the simulated hardware does not have."""


@dataclass(frozen=True)
class BenchDefinition:
    """A bench: name, one-line description, [plant] model, the simulation factory, the
    roles of the non-CAN sources its in-process simulation serves (none by default), and
    the [dut] model with the [plant] defaults it gives (docs/architecture.md, "The device
    under test")."""

    name: str
    description: str
    plant_model: type[BaseModel]
    build_sim: SimFactory
    served_roles: Mapping[str, NodeRole] = field(default_factory=dict)
    """Node name -> role of what `Simulation.served` holds (checked before a run)."""
    dut_model: type[BaseModel] = NoDeviceDescription
    """The model of [dut]: the device under test as its description gives it."""
    plant_defaults: PlantDefaults | None = None
    """[plant] keys that follow [dut], from the validated description (None: none)."""

    @property
    def default_config(self) -> Path:
        """The shipped default config, bench/benches/configs/NAME.toml."""
        return Path(str(resources.files("bench.benches") / "configs" / f"{self.name}.toml"))


def get_bench(name: str) -> BenchDefinition:
    """The definition of bench `name`; ConfigError naming it when there is none."""
    target = BENCHES.get(name)
    if target is None:
        raise ConfigError(f"'bench.name' = {name!r}: unknown bench (one of {', '.join(BENCHES)})")
    module, _, attribute = target.partition(":")
    definition: BenchDefinition = getattr(importlib.import_module(module), attribute)
    return definition
