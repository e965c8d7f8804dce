"""Virtual device kinds by name, and the factory of the `single-drive` simulated bench."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import fields
from typing import Any

import can

from protocols.od import EPOS4_EDS_PATH
from sim.epos.drive import VirtualEpos4
from sim.faults import FaultInjection
from sim.plants.free_motor import FreeMotorParams, FreeMotorPlant
from sim.sensors import EncoderNode, ForceSensorNode
from sim.simbench import SimBench
from sim.virtual_device import VirtualDevice

DEVICE_CLASSES: dict[str, type[VirtualDevice]] = {
    "epos4": VirtualEpos4,
    "encoder": EncoderNode,
    "force_sensor": ForceSensorNode,
}
"""Device kind ([nodes.NAME] kind, as drivers.registry names the master side) -> class."""


def device_class(kind: str) -> type[VirtualDevice]:
    """The virtual-device class of `kind`; ValueError naming the known kinds otherwise."""
    try:
        return DEVICE_CLASSES[kind]
    except KeyError:
        raise ValueError(f"unknown device kind {kind!r}; known: "
                         f"{', '.join(sorted(DEVICE_CLASSES))}") from None


def free_motor_params(plant_config: object) -> FreeMotorParams:
    """FreeMotorParams from the [plant] section: every field it names, defaults for the rest."""
    return FreeMotorParams(**{f.name: getattr(plant_config, f.name)
                              for f in fields(FreeMotorParams) if hasattr(plant_config, f.name)})


def _device(name: str, node: Any, params: FreeMotorParams, first_axis: str) -> VirtualDevice:
    """The virtual device of [nodes.NAME] `node` (kind, node_id and the kind's options)."""
    cls = device_class(node.kind)
    od_file = node.od_file
    if cls is VirtualEpos4:
        return VirtualEpos4(node.node_id, name, od_path=od_file or EPOS4_EDS_PATH,
                            increments_per_rev=node.increments_per_rev,
                            rated_torque_uNm=node.rated_torque_micro_nm,
                            nominal_inertia_kg_m2=params.inertia_kg_m2)
    sensor = node.sensor
    options = {"od_path": od_file} if od_file else {}
    if cls is EncoderNode:
        return EncoderNode(node.node_id, sensor or f"{first_axis}_angle_rad",
                           counts_per_rev=node.counts_per_rev, gear_ratio=node.gear_ratio,
                           signed=node.signed, **options)
    return ForceSensorNode(node.node_id, sensor or "force_n", integer=node.integer, **options)


def build_single_drive(bus: can.BusABC, config: Any, realtime: bool = False) -> SimBench:
    """The `single-drive` bench: one free motor per drive node, named after the node.

    config: the run configuration; read are bench.cycle_period_s (s, the period until a
    device is told one) and bench.substeps, every [nodes.NAME] (kind "epos4":
    node_id, od_file, increments_per_rev, rated_torque_micro_nm; "encoder": node_id,
    counts_per_rev, gear_ratio, sensor, signed; "force_sensor": node_id, sensor, integer;
    od_file for every kind, None for the shipped file), the [plant]
    fields of FreeMotorParams (inertia_kg_m2, viscous_nm_s_per_rad, coulomb_nm, stop_low_rad,
    stop_high_rad; the same for every motor) and sim.faults (kind, node_id, at_s, emcy_code).
    """
    nodes: Mapping[str, Any] = config.nodes
    params = free_motor_params(config.plant)
    axes = [name for name, node in nodes.items() if device_class(node.kind) is VirtualEpos4]
    if not axes:
        raise ValueError("the single-drive bench needs at least one drive node")
    plant = FreeMotorPlant([params] * len(axes), axes)
    devices = [_device(name, node, params, axes[0]) for name, node in nodes.items()]
    faults = [FaultInjection(f.kind, f.node_id, f.at_s, f.emcy_code) for f in config.sim.faults]
    return SimBench(bus, devices, plant, substeps=config.bench.substeps,
                    default_cycle_period_s=config.bench.cycle_period_s, realtime=realtime,
                    faults=faults)
