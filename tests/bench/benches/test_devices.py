"""Device registry and the single-drive bench factory."""

from __future__ import annotations

from types import SimpleNamespace

import can
import pytest

from bench.benches.devices import build_single_drive, device_class
from protocols.nmt import NmtCommand
from sim.epos.drive import VirtualEpos4
from sim.sensors import EncoderNode, ForceSensorNode


def test_device_kinds_by_name():
    assert device_class("epos4") is VirtualEpos4
    assert device_class("encoder") is EncoderNode
    assert device_class("force_sensor") is ForceSensorNode
    with pytest.raises(ValueError, match="unknown device kind 'vsa'"):
        device_class("vsa")


def _epos(node_id: int) -> SimpleNamespace:
    return SimpleNamespace(kind="epos4", node_id=node_id, od_file=None, increments_per_rev=2048,
                           rated_torque_micro_nm=300_000)


def _config(nodes: dict, faults=()) -> SimpleNamespace:
    return SimpleNamespace(
        bench=SimpleNamespace(cycle_period_s=0.002, substeps=4),
        nodes=nodes,
        plant=SimpleNamespace(inertia_kg_m2=3e-5, coulomb_nm=0.0),
        sim=SimpleNamespace(faults=faults))


def test_single_drive_bench_from_a_run_configuration(channel):
    bus = can.Bus(interface="virtual", channel=channel)
    fault = SimpleNamespace(kind="heartbeat_stop", node_id=3, at_s=1.0, emcy_code=0x1000)
    nodes = {"motor1": _epos(1), "motor2": _epos(2), "motor3": _epos(3),
             "output": SimpleNamespace(kind="encoder", node_id=10, od_file=None,
                                       counts_per_rev=2000, gear_ratio=4.0, sensor=None,
                                       signed=False)}
    try:
        sim = build_single_drive(bus, _config(nodes, [fault]))
        assert sim.plant.axes == ("motor1", "motor2", "motor3")
        assert [p.inertia_kg_m2 for p in sim.plant.params] == [3e-5] * 3
        assert sim.substeps == 4 and not sim.realtime
        drive = sim.device(3)
        assert isinstance(drive, VirtualEpos4) and drive.axis == 2
        assert drive.node.store.get(0x6076) == 300_000
        assert isinstance(sim.device(10), EncoderNode)
        assert sim.device(10).sensor == "motor1_angle_rad"
        sim.power_on()
        assert drive.units.rated_torque_uNm == 300_000
        sim.device(1).node.nmt(NmtCommand.RESET_NODE)
        assert sim.device(1).node.store.get(0x6076) == 300_000  # the stored value survives
    finally:
        bus.shutdown()


def test_single_drive_bench_needs_a_drive(channel):
    bus = can.Bus(interface="virtual", channel=channel)
    try:
        with pytest.raises(ValueError, match="at least one drive"):
            build_single_drive(bus, _config({}))
    finally:
        bus.shutdown()
