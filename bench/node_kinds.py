"""Node kinds: the [nodes.NAME] model of each kind and how its driver is built.

A bench's config lists its nodes by name ([nodes.motor1] kind = "epos4", node_id = 1, ...).
Each kind maps to a config model (units and limits, SI with
the unit in the name), to a function that builds the master-side driver, and to the data
lengths of the frames it puts on the bus every cycle. Drives (CiA 402 with cyclic set-points)
are handed to procedures as `ctx.drives` as well as `ctx.nodes`. The same models also carry
what a simulated bench needs to emulate the node (e.g. an encoder's plant `sensor`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, Self, TextIO

from pydantic import BaseModel, Field, model_validator

from bench.config import RunConfig, StrictModel
from drivers.canopen_node import NodeConfig
from drivers.drive_config import DriveConfig
from drivers.drive_limits import DriveLimits
from drivers.encoder import Encoder
from drivers.epos import Epos4Drive
from drivers.force_sensor import ForceSensor
from drivers.interfaces import Drive
from drivers.network import MasterNetwork
from drivers.slider import SliderAxis
from drivers.slider_limits import SliderGeometry, SliderLimits
from protocols.busload import check_schedule, cycle_load
from protocols.od import (
    ENCODER_EDS_PATH,
    EPOS4_EDS_PATH,
    FORCE_SENSOR_EDS_PATH,
    encoder_dictionary,
    force_sensor_dictionary,
    load_od,
)
from protocols.units import DriveUnits


class NodeBase(StrictModel):
    """What every node has: its id, its EDS/DCF and its communication timing (s)."""

    node_id: int = Field(ge=1, le=127)
    od_file: str | None = None
    """EDS or DCF of the device; None: the one shipped for the kind."""
    heartbeat_period_s: float = Field(0.1, ge=0, le=60)
    heartbeat_timeout_s: float = Field(0.35, gt=0, le=600)
    boot_timeout_s: float = Field(2.0, gt=0, le=60)
    sdo_timeout_s: float = Field(0.5, gt=0, le=10)

    def communication(self, cycle_period_s: float) -> dict[str, float]:
        """Keyword arguments of drivers.canopen_node.NodeConfig (and DriveConfig)."""
        return {"cycle_period_s": cycle_period_s, "heartbeat_period_s": self.heartbeat_period_s,
                "heartbeat_timeout_s": self.heartbeat_timeout_s,
                "boot_timeout_s": self.boot_timeout_s, "sdo_timeout_s": self.sdo_timeout_s}

    def od(self, default: Path) -> Any:
        """The node's object dictionary (its od_file, else `default`)."""
        return load_od(self.od_file or default, self.node_id)


class DriveNodeBase(NodeBase):
    """An EPOS4 drive: motor encoder and rated torque as the device needs them."""

    increments_per_rev: int = Field(gt=0)
    """Encoder quadrature counts per motor revolution."""
    rated_torque_micro_nm: int = Field(gt=0)
    """Motor rated torque 0x6076 (micro-N m, as the EPOS4 stores it)."""
    max_torque_nm: float = Field(gt=0)
    following_error_window_rad: float | None = Field(None, gt=0)
    """Device following-error window 0x6065 (motor shaft); None keeps the device's."""

    def drive_config(self, cycle_period_s: float) -> DriveConfig:
        """The drivers' DriveConfig of this node."""
        return DriveConfig(**self.communication(cycle_period_s),
                           following_error_window_rad=self.following_error_window_rad)


class EposNodeConfig(DriveNodeBase):
    """[nodes.NAME] kind "epos4": an EPOS4 on a motor shaft (SI, motor side)."""

    kind: Literal["epos4"]
    position_limits_rad: tuple[float, float] = (-100.0, 100.0)
    max_velocity_rad_s: float = Field(gt=0)

    @model_validator(mode="after")
    def _limits_ordered(self) -> Self:
        low, high = self.position_limits_rad
        if not (math.isfinite(low) and math.isfinite(high) and low < high):
            raise ValueError(f"position_limits_rad {low}..{high}: need finite min < max")
        return self


class SliderNodeConfig(DriveNodeBase):
    """[nodes.NAME] kind "slider": an EPOS4 moving a slider along a rail (m)."""

    kind: Literal["slider"]
    gear_ratio: float = Field(1.0, gt=0)
    """Motor revolutions per output (spindle, pulley) revolution."""
    lead_m_per_rev: float = Field(gt=0)
    """Slider travel per output revolution (m)."""
    travel_m: tuple[float, float]
    max_speed_m_s: float = Field(gt=0)
    zero_m: float = 0.0
    """Slider position at which the drive reads 0 increments (m)."""

    @model_validator(mode="after")
    def _travel_ordered(self) -> Self:
        if not self.travel_m[0] < self.travel_m[1]:
            raise ValueError(f"travel_m {self.travel_m}: need min < max")
        return self


class EncoderNodeConfig(NodeBase):
    """[nodes.NAME] kind "encoder": a CiA 406 encoder watching a shaft through a gear."""

    kind: Literal["encoder"]
    counts_per_rev: int = Field(gt=0)
    """Counts per encoder revolution (quadrature counts for an incremental encoder)."""
    gear_ratio: float = 1.0
    """Encoder revolutions per revolution of the watched shaft."""
    sensor: str | None = None
    """Simulated benches: the plant sensor the virtual encoder reads (rad)."""
    signed: bool = False
    """Position value INTEGER32 (True) or UNSIGNED32."""


class ForceSensorNodeConfig(NodeBase):
    """[nodes.NAME] kind "force_sensor": a CiA 404 load-cell amplifier (N)."""

    kind: Literal["force_sensor"]
    sensor: str | None = None
    """Simulated benches: the plant sensor the virtual load cell reads (N)."""
    integer: bool = False
    """Process value INTEGER32 with decimal digits (True) or REAL32."""


def _epos(network: MasterNetwork, node: EposNodeConfig, cycle_period_s: float) -> Epos4Drive:
    units = DriveUnits(node.increments_per_rev, node.rated_torque_micro_nm)
    limits = DriveLimits(node.position_limits_rad, node.max_velocity_rad_s, node.max_torque_nm)
    return Epos4Drive(network, node.node_id, node.od(EPOS4_EDS_PATH), units, limits,
                      node.drive_config(cycle_period_s))


def _slider(network: MasterNetwork, node: SliderNodeConfig, cycle_period_s: float
            ) -> SliderAxis:
    units = DriveUnits(node.increments_per_rev, node.rated_torque_micro_nm)
    geometry = SliderGeometry(node.lead_m_per_rev, node.gear_ratio, node.zero_m)
    limits = SliderLimits(node.travel_m, node.max_speed_m_s, node.max_torque_nm)
    drive = Epos4Drive(network, node.node_id, node.od(EPOS4_EDS_PATH), units,
                       limits.drive_limits(geometry), node.drive_config(cycle_period_s))
    return SliderAxis(drive, geometry, limits)


def _encoder(network: MasterNetwork, node: EncoderNodeConfig, cycle_period_s: float
             ) -> Encoder:
    od = encoder_dictionary(node.node_id, signed=node.signed,
                            od_path=node.od_file or ENCODER_EDS_PATH)
    return Encoder(network, node.node_id, od, node.counts_per_rev,
                   node.gear_ratio, NodeConfig(**node.communication(cycle_period_s)))


def _force_sensor(network: MasterNetwork, node: ForceSensorNodeConfig, cycle_period_s: float
                  ) -> ForceSensor:
    od = force_sensor_dictionary(node.node_id, integer=node.integer,
                                 od_path=node.od_file or FORCE_SENSOR_EDS_PATH)
    return ForceSensor(network, node.node_id, od, NodeConfig(**node.communication(cycle_period_s)))


def _drive_frames(drive: Drive) -> list[int]:
    """Every TPDO and the largest RPDO: a drive sends one RPDO per cycle, by mode."""
    return [*(layout.size for layout in drive.tpdos), max(layout.size for layout in drive.rpdos)]


def _sensor_frames(sensor: Encoder | ForceSensor) -> list[int]:
    """The one synchronous TPDO."""
    return [sensor.tpdo.size]


@dataclass(frozen=True)
class NodeKind:
    """A node kind: config model, driver factory, per-cycle frames, and whether it drives."""

    model: type[BaseModel]
    driver: Callable[[MasterNetwork, Any, float], Any]
    """(network, node config, cycle period in s) -> driver, sending nothing yet."""
    cycle_frames: Callable[[Any], list[int]]
    """Data lengths (bytes) of the frames the node's driver exchanges every cycle."""
    is_drive: bool


NODE_KINDS: dict[str, NodeKind] = {
    "epos4": NodeKind(EposNodeConfig, _epos, _drive_frames, is_drive=True),
    "slider": NodeKind(SliderNodeConfig, _slider, _drive_frames, is_drive=True),
    "encoder": NodeKind(EncoderNodeConfig, _encoder, _sensor_frames, is_drive=False),
    "force_sensor": NodeKind(ForceSensorNodeConfig, _force_sensor, _sensor_frames,
                             is_drive=False),
}
NODE_MODELS: dict[str, type[BaseModel]] = {kind: k.model for kind, k in NODE_KINDS.items()}


@dataclass(frozen=True)
class Nodes:
    """The drivers of a bench's nodes by node name, and the frames they exchange per cycle."""

    drivers: Mapping[str, Any]
    drives: Mapping[str, Any]
    frames_dlc: tuple[int, ...]
    """Data lengths of one cycle's frames, SYNC (0 bytes) first."""

    def check_bus_load(self, cycle_period_s: float, bitrate: int, warn_to: TextIO
                       ) -> dict[str, object]:
        """Bus load of the cycle schedule: BusOverload above 100 %, a warning above 70 %."""
        warn = check_schedule(self.frames_dlc, cycle_period_s, bitrate)
        load = cycle_load(self.frames_dlc, cycle_period_s, bitrate)
        if warn:
            print(f"bench: warning: bus load {load:.0%} per cycle (> 70 %)", file=warn_to)
        return {"load_fraction": load, "frames_per_cycle": len(self.frames_dlc),
                "bitrate": bitrate, "cycle_period_s": cycle_period_s, "warning": warn}

    def configure(self) -> None:
        """Bring every node up: boot-up or SDO answer, configuration, PDO mapping, NMT start."""
        for driver in self.drivers.values():
            driver.configure()


def build_nodes(network: MasterNetwork, config: RunConfig) -> Nodes:
    """The driver of every [nodes.NAME] of `config`, constructed but not yet configured."""
    kinds = {name: NODE_KINDS[node.kind] for name, node in config.nodes.items()}
    drivers = {name: kinds[name].driver(network, node, config.bench.cycle_period_s)
               for name, node in config.nodes.items()}
    frames = [0, *(dlc for name, d in drivers.items() for dlc in kinds[name].cycle_frames(d))]
    return Nodes(drivers, {name: d for name, d in drivers.items() if kinds[name].is_drive},
                 tuple(frames))
