"""Node kinds, the one registry: for each kind its [nodes.NAME] model, its driver and its
simulated device.

A bench's config lists its nodes by name ([nodes.motor1] kind = "epos4", node_id = 1, ...).
Each kind maps to a config model (units and limits, SI with the unit in the name), to a
function that builds the master-side driver, to one that builds the virtual device of a
simulated bench, to the data lengths of the frames it puts on the bus every cycle and to the
roles it can fill for a procedure. Drives (CiA 402 with cyclic set-points) are handed to
procedures as `ctx.drives` as well as `ctx.nodes`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal, Self, TextIO

from pydantic import Field, model_validator

from bench.config import ConfigError, NodeSection, RunConfig
from drivers.canopen_node import NodeConfig
from drivers.cia402 import Cia402Drive
from drivers.drive_config import ALL_FEEDBACK, DriveConfig, Feedback
from drivers.drive_limits import DriveLimits
from drivers.encoder import Encoder
from drivers.epos import Epos4Drive
from drivers.force_sensor import ForceSensor
from drivers.interfaces import Drive
from drivers.network import MasterNetwork
from drivers.slider import SliderAxis
from drivers.slider_limits import SliderGeometry, SliderLimits
from procedures.base import NodeRole
from protocols.busload import check_schedule, cycle_load
from protocols.objects import MAX_PROFILE_VELOCITY, MAX_TORQUE, SOFTWARE_POSITION_LIMIT
from protocols.od import (
    CIA402_EDS_PATH,
    ENCODER_EDS_PATH,
    EPOS4_EDS_PATH,
    FORCE_SENSOR_EDS_PATH,
    encoder_dictionary,
    force_sensor_dictionary,
    load_od,
)
from protocols.units import DriveUnits, VelocityUnit
from sim.cia402.drive import VirtualCia402Drive
from sim.epos.drive import VirtualEpos4
from sim.plant import Plant
from sim.sensors import EncoderNode, ForceSensorNode
from sim.virtual_device import VirtualDevice


@dataclass(frozen=True)
class RunSettings:
    """What a run tells every driver besides its node's config."""

    cycle_period_s: float
    drive_feedback: frozenset[Feedback] = ALL_FEEDBACK
    """Actual values the drives send every SYNC besides statusword and position: what the
    run's procedure reads (Procedure.drive_feedback)."""
    master_heartbeat: tuple[int, float] | None = None
    """(master node-ID, timeout in s) every drive's heartbeat consumer watches, or None."""


class NodeBase(NodeSection):
    """What every node has: its id, its EDS/DCF and its communication timing (s)."""

    od_file: str | None = None
    """EDS or DCF of the device; None: the one shipped for the kind."""
    heartbeat_period_s: float = Field(0.1, ge=0, le=60)
    heartbeat_timeout_s: float = Field(0.35, gt=0, le=600)
    boot_timeout_s: float = Field(2.0, gt=0, le=60)
    sdo_timeout_s: float = Field(0.5, gt=0, le=10)

    @model_validator(mode="after")
    def _heartbeat_timeout_covers_its_period(self) -> Self:
        if self.heartbeat_period_s > 0 and self.heartbeat_timeout_s <= self.heartbeat_period_s:
            raise ValueError(f"heartbeat_timeout_s {self.heartbeat_timeout_s} s must exceed "
                             f"heartbeat_period_s {self.heartbeat_period_s} s, or every "
                             "heartbeat would be reported lost")
        return self

    @model_validator(mode="after")
    def _od_file_readable(self) -> Self:
        if self.od_file is not None:
            if not Path(self.od_file).is_file():
                raise ValueError(f"od_file '{self.od_file}' not found (or not a file)")
            try:
                load_od(self.od_file, self.node_id)
            except Exception as error:  # canopen raises whatever its parser meets
                first_line = str(error).strip().splitlines()[0] if str(error).strip() else ""
                raise ValueError(f"od_file '{self.od_file}' is no readable EDS/DCF: "
                                 f"{type(error).__name__} {first_line}".rstrip()) from None
        return self

    def node_config(self, run: RunSettings) -> NodeConfig:
        """The drivers' communication settings of this node in a run."""
        return NodeConfig(cycle_period_s=run.cycle_period_s,
                          heartbeat_period_s=self.heartbeat_period_s,
                          heartbeat_timeout_s=self.heartbeat_timeout_s,
                          boot_timeout_s=self.boot_timeout_s, sdo_timeout_s=self.sdo_timeout_s)

    def od(self, default: Path) -> Any:
        """The node's object dictionary (its od_file, else `default`)."""
        return load_od(self.od_file or default, self.node_id)


class DriveNodeBase(NodeBase):
    """A CiA 402 drive: motor encoder, rated torque and torque limit (motor shaft, SI)."""

    increments_per_rev: int = Field(gt=0)
    """Encoder quadrature counts per motor revolution."""
    rated_torque_nm: float = Field(gt=0)
    """Motor rated torque (0x6076, which the drivers write in the drive's own unit); target
    and actual torque are per-mille of it."""
    max_torque_nm: float = Field(gt=0)
    following_error_window_rad: float | None = Field(None, gt=0)
    """Device following-error window 0x6065 (motor shaft); None keeps the device's."""

    def drive_config(self, run: RunSettings) -> DriveConfig:
        """The drivers' DriveConfig of this node in a run."""
        return DriveConfig(**{**asdict(self.node_config(run)),
                              "master_heartbeat": run.master_heartbeat},
                           following_error_window_rad=self.following_error_window_rad,
                           feedback=run.drive_feedback)


    def units(self) -> DriveUnits:
        """The drivers' scale factors of this drive."""
        return DriveUnits(self.increments_per_rev, round(self.rated_torque_nm * 1e6))

    @model_validator(mode="after")
    def _torque_limit_fits_the_drive(self) -> Self:
        self.units().nm_to_permille(self.max_torque_nm, MAX_TORQUE)  # ValueError names it
        return self


class RotaryNodeConfig(DriveNodeBase):
    """A drive on a motor shaft: position range and speed limit (rad, rad/s)."""

    position_limits_rad: tuple[float, float] = (-100.0, 100.0)
    max_velocity_rad_s: float = Field(gt=0)

    @model_validator(mode="after")
    def _limits_ordered(self) -> Self:
        low, high = self.position_limits_rad
        if not (math.isfinite(low) and math.isfinite(high) and low < high):
            raise ValueError(f"position_limits_rad {low}..{high}: need finite min < max")
        return self

    @model_validator(mode="after")
    def _limits_fit_the_drive(self) -> Self:
        units = self.units()  # each conversion's ValueError names the object and its range
        for position_rad in self.position_limits_rad:
            units.rad_to_increments(position_rad, SOFTWARE_POSITION_LIMIT)
        units.velocity_scale(VelocityUnit.RPM).to_device(self.max_velocity_rad_s,
                                                         MAX_PROFILE_VELOCITY)
        return self

    def limits(self) -> DriveLimits:
        """The drivers' safety limits of this drive."""
        return DriveLimits(self.position_limits_rad, self.max_velocity_rad_s, self.max_torque_nm)


class EposNodeConfig(RotaryNodeConfig):
    """[nodes.NAME] kind "epos4": a maxon EPOS4 on a motor shaft (SI, motor side)."""

    kind: Literal["epos4"]


class Cia402NodeConfig(RotaryNodeConfig):
    """[nodes.NAME] kind "cia402": a CiA 402 servo drive without vendor quirks (0x6076 in
    mN m, velocities in rpm) on a motor shaft (SI, motor side)."""

    kind: Literal["cia402"]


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
    home_switch_m: float | None = None
    """Where the rail's home switch changes state (m; active on the idler side): homing
    there makes the drive's positions the rail's. None: the rail has no home switch."""

    @model_validator(mode="after")
    def _travel_ordered(self) -> Self:
        if not self.travel_m[0] < self.travel_m[1]:
            raise ValueError(f"travel_m {self.travel_m}: need min < max")
        switch = self.home_switch_m
        if switch is not None and not self.travel_m[0] < switch < self.travel_m[1]:
            raise ValueError(f"home_switch_m {switch} m lies outside travel_m {self.travel_m}: "
                             "homing would drive the slider beyond its travel")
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


def _epos(network: MasterNetwork, node: EposNodeConfig, run: RunSettings) -> Epos4Drive:
    return Epos4Drive(network, node.node_id, node.od(EPOS4_EDS_PATH), node.units(),
                      node.limits(), node.drive_config(run))


def _cia402(network: MasterNetwork, node: Cia402NodeConfig, run: RunSettings) -> Cia402Drive:
    return Cia402Drive(network, node.node_id, node.od(CIA402_EDS_PATH), node.units(),
                       node.limits(), node.drive_config(run))


def _slider(network: MasterNetwork, node: SliderNodeConfig, run: RunSettings) -> SliderAxis:
    geometry = SliderGeometry(node.lead_m_per_rev, node.gear_ratio, node.zero_m)
    limits = SliderLimits(node.travel_m, node.max_speed_m_s, node.max_torque_nm)
    drive = Epos4Drive(network, node.node_id, node.od(EPOS4_EDS_PATH), node.units(),
                       limits.drive_limits(geometry), node.drive_config(run))
    return SliderAxis(drive, geometry, limits, node.home_switch_m)


def _encoder(network: MasterNetwork, node: EncoderNodeConfig, run: RunSettings) -> Encoder:
    od = encoder_dictionary(node.node_id, signed=node.signed,
                            od_path=node.od_file or ENCODER_EDS_PATH)
    return Encoder(network, node.node_id, od, node.counts_per_rev,
                   node.gear_ratio, node.node_config(run))


def _force_sensor(network: MasterNetwork, node: ForceSensorNodeConfig, run: RunSettings
                  ) -> ForceSensor:
    od = force_sensor_dictionary(node.node_id, integer=node.integer,
                                 od_path=node.od_file or FORCE_SENSOR_EDS_PATH)
    return ForceSensor(network, node.node_id, od, node.node_config(run))


@dataclass(frozen=True)
class SimulatedHardware:
    """What a simulated bench's plant offers the virtual devices of its nodes."""

    bench: str
    plant: Plant
    default_sensors: Mapping[str, str]
    """Node kind -> the plant sensor its virtual device reads unless the node names one."""
    power_on_positions_rad: Mapping[str, float] = field(default_factory=dict)
    """Plant axis -> the position actual (rad) its drive shows at power-on (0 if absent)."""

    def axis(self, name: str) -> int:
        """The plant axis a drive node `name` drives (the axis of the same name)."""
        if name not in self.plant.axes:
            raise ConfigError(f"'nodes.{name}': the {self.bench} plant has no axis '{name}' "
                              f"for this drive (axes: {', '.join(self.plant.axes)})")
        return self.plant.axes.index(name)

    def home_switch(self, name: str) -> str | None:
        """The plant's home switch on the axis of drive node `name`, if it has one
        (sensor "<axis>_home_switch")."""
        sensor = f"{name}_home_switch"
        return sensor if sensor in self.plant.sensor_names else None

    def sensor(self, name: str, kind: str, configured: str | None) -> str:
        """The plant sensor sensor node `name` reads: its own `sensor`, else the default."""
        sensor = configured or self.default_sensors.get(kind)
        if sensor is None or sensor not in self.plant.sensor_names:
            raise ConfigError(f"'nodes.{name}.sensor' = {sensor!r}: the {self.bench} plant has "
                              f"no such sensor (sensors: {', '.join(self.plant.sensor_names)})")
        return sensor


def _epos_device(name: str, node: EposNodeConfig | SliderNodeConfig,
                 hardware: SimulatedHardware) -> VirtualDevice:
    axis = hardware.axis(name)
    return VirtualEpos4(node.node_id, name, od_path=node.od_file or EPOS4_EDS_PATH,
                        increments_per_rev=node.increments_per_rev,
                        rated_torque_uNm=node.units().rated_torque_uNm,
                        nominal_inertia_kg_m2=hardware.plant.axis_inertia_kg_m2(axis),
                        power_on_position_rad=hardware.power_on_positions_rad.get(name, 0.0),
                        home_switch_sensor=hardware.home_switch(name))


def _cia402_device(name: str, node: Cia402NodeConfig, hardware: SimulatedHardware
                   ) -> VirtualDevice:
    axis = hardware.axis(name)
    return VirtualCia402Drive(node.node_id, name, od_path=node.od_file or CIA402_EDS_PATH,
                              increments_per_rev=node.increments_per_rev,
                              rated_torque_nm=node.rated_torque_nm,
                              nominal_inertia_kg_m2=hardware.plant.axis_inertia_kg_m2(axis),
                              power_on_position_rad=hardware.power_on_positions_rad.get(name,
                                                                                        0.0))


def _encoder_device(name: str, node: EncoderNodeConfig, hardware: SimulatedHardware
                    ) -> VirtualDevice:
    return EncoderNode(node.node_id, hardware.sensor(name, node.kind, node.sensor),
                       od_path=node.od_file or ENCODER_EDS_PATH,
                       counts_per_rev=node.counts_per_rev, gear_ratio=node.gear_ratio,
                       signed=node.signed)


def _force_sensor_device(name: str, node: ForceSensorNodeConfig, hardware: SimulatedHardware
                         ) -> VirtualDevice:
    return ForceSensorNode(node.node_id, hardware.sensor(name, node.kind, node.sensor),
                           od_path=node.od_file or FORCE_SENSOR_EDS_PATH, integer=node.integer)


def _drive_frames(drive: Drive) -> list[int]:
    """Every TPDO and the largest RPDO: a drive sends the one RPDO of its mode per cycle."""
    return [*(layout.size for layout in drive.tpdos), max(layout.size for layout in drive.rpdos)]


def _sensor_frames(sensor: Encoder | ForceSensor) -> list[int]:
    """The one synchronous TPDO."""
    return [sensor.tpdo.size]


@dataclass(frozen=True)
class NodeKind:
    """A node kind: its [nodes.NAME] model, the master's driver and the simulated device of
    the kind, the frames its driver exchanges every cycle, and the roles it can fill in a
    procedure (procedures.base.NodeRole)."""

    model: type[NodeBase]
    driver: Callable[[MasterNetwork, Any, RunSettings], Any]
    """(network, node config, the run's settings) -> driver, sending nothing yet."""
    device: Callable[[str, Any, SimulatedHardware], VirtualDevice]
    """(node name, node config, the simulated bench's plant) -> virtual device."""
    cycle_frames: Callable[[Any], list[int]]
    """Data lengths (bytes) of the frames the node's driver exchanges every cycle."""
    roles: frozenset[NodeRole]

    @property
    def is_drive(self) -> bool:
        """A CiA 402 drive with cyclic set-points (handed to procedures as `ctx.drives`)."""
        return NodeRole.DRIVE in self.roles


NODE_KINDS: dict[str, NodeKind] = {
    "epos4": NodeKind(EposNodeConfig, _epos, _epos_device, _drive_frames,
                      frozenset({NodeRole.DRIVE})),
    "cia402": NodeKind(Cia402NodeConfig, _cia402, _cia402_device, _drive_frames,
                       frozenset({NodeRole.DRIVE})),
    "slider": NodeKind(SliderNodeConfig, _slider, _epos_device, _drive_frames,
                       frozenset({NodeRole.DRIVE, NodeRole.SLIDER})),
    "encoder": NodeKind(EncoderNodeConfig, _encoder, _encoder_device, _sensor_frames,
                        frozenset({NodeRole.ENCODER})),
    "force_sensor": NodeKind(ForceSensorNodeConfig, _force_sensor, _force_sensor_device,
                             _sensor_frames, frozenset({NodeRole.FORCE_SENSOR})),
}
"""Every node kind by the name [nodes.NAME] kind gives. A new kind is one entry here, its
driver (drivers/) and its simulated device (sim/): see docs/architecture.md."""
NODE_MODELS: dict[str, type[NodeBase]] = {kind: k.model for kind, k in NODE_KINDS.items()}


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


def build_nodes(network: MasterNetwork, config: RunConfig,
                drive_feedback: frozenset[Feedback] = ALL_FEEDBACK) -> Nodes:
    """The driver of every [nodes.NAME] of `config`, constructed but not yet configured;
    the drives send `drive_feedback` besides statusword and position."""
    kinds = {name: NODE_KINDS[node.kind] for name, node in config.nodes.items()}
    bench = config.bench
    run = RunSettings(bench.cycle_period_s, drive_feedback,
                      (bench.master_node_id, bench.master_heartbeat_timeout_s))
    drivers = {name: kinds[name].driver(network, node, run)
               for name, node in config.nodes.items()}
    frames = [0, *(dlc for name, d in drivers.items() for dlc in kinds[name].cycle_frames(d))]
    return Nodes(drivers, {name: d for name, d in drivers.items() if kinds[name].is_drive},
                 tuple(frames))


def check_required_nodes(procedure: str, required: Mapping[str, NodeRole], config: RunConfig,
                         *, bench: str, served: Mapping[str, NodeRole]) -> None:
    """Refuse, before a run, a bench without a node `procedure` needs in the role it needs.

    served: roles of the non-CAN sources the bench's in-process simulation serves (empty
    when the run talks to a real or external bus).
    """
    for name, role in required.items():
        node = config.nodes.get(name)
        if node is not None:
            if role not in NODE_KINDS[node.kind].roles:
                kinds = ", ".join(kind for kind, k in NODE_KINDS.items() if role in k.roles)
                raise ConfigError(f"'nodes.{name}.kind' = {node.kind!r}: {procedure} needs "
                                  f"node '{name}' as a {role} (kind {kinds})")
        elif served.get(name) is not role:
            have = ", ".join(f"{n} ({node.kind})" for n, node in config.nodes.items())
            raise ConfigError(f"{procedure} needs node '{name}' ({role}), which bench "
                              f"'{bench}' does not have (it has {have or 'no nodes'})")
