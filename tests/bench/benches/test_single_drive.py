"""The single-drive bench: free motors named after the drive nodes, devices from the node
kinds, faults from [sim], and the config errors its simulated hardware names."""

from __future__ import annotations

from dataclasses import replace

import can
import pytest

from bench.benches.single_drive import build_single_drive
from bench.config import ConfigError, OpenSection, validate_nodes
from bench.node_kinds import NODE_MODELS
from bench.session import load_config
from protocols.nmt import NmtCommand
from protocols.objects import MOTOR_RATED_TORQUE
from sim.epos.drive import VirtualEpos4
from sim.sensors import EncoderNode

EPOS = "{kind='epos4', increments_per_rev=2048, rated_torque_nm=0.3, " \
       "max_velocity_rad_s=100.0, max_torque_nm=0.5, node_id=%d}"


def epos_table(node_id: int) -> dict[str, object]:
    """The drive node of EPOS as a table."""
    return {"kind": "epos4", "increments_per_rev": 2048, "rated_torque_nm": 0.3,
            "max_velocity_rad_s": 100.0, "max_torque_nm": 0.5, "node_id": node_id}


def config(*sets: str):
    """The single-drive config with `--set`s (the procedure section left open)."""
    return load_config("single-drive", None, sets, None, OpenSection)[1]


def test_a_free_motor_per_drive_node_and_a_device_per_node(channel):
    run = config("bench.cycle_period_s=0.002", "bench.substeps=4",
                 "plant.inertia_kg_m2=3e-5", "plant.coulomb_nm=0.0",
                 f"nodes.motor1={EPOS % 1}", f"nodes.motor2={EPOS % 2}", f"nodes.motor3={EPOS % 3}",
                 "nodes.output={kind='encoder', node_id=10, counts_per_rev=2000, gear_ratio=4.0}",
                 "sim.faults=[{kind='heartbeat_stop', node_id=3, at_s=1.0}]")
    bus = can.Bus(interface="virtual", channel=channel)
    try:
        sim = build_single_drive(bus, run).bench
        assert sim.plant.axes == ("motor1", "motor2", "motor3")
        assert [p.inertia_kg_m2 for p in sim.plant.params] == [3e-5] * 3
        assert sim.substeps == 4 and not sim.realtime
        drive = sim.device(3)
        assert isinstance(drive, VirtualEpos4) and drive.axis == 2
        assert drive.node.store.get(MOTOR_RATED_TORQUE) == 300_000
        encoder = sim.device(10)
        assert isinstance(encoder, EncoderNode) and encoder.sensor == "motor1_angle_rad"
        sim.power_on()
        assert drive.units.rated_torque_uNm == 300_000
        sim.device(1).node.nmt(NmtCommand.RESET_NODE)
        assert sim.device(1).node.store.get(MOTOR_RATED_TORQUE) == 300_000  # stored, kept
    finally:
        bus.shutdown()


ENCODER = {"kind": "encoder", "node_id": 10, "counts_per_rev": 2000}


@pytest.mark.parametrize(("nodes", "message"), [
    ({"output": ENCODER}, "the single-drive bench needs at least one drive node in [nodes]"),
    ({"motor1": {**epos_table(1)}, "output": {**ENCODER, "sensor": "torque_nm"}},
     "'nodes.output.sensor' = 'torque_nm': the single-drive plant has no such sensor "
     "(sensors: motor1_angle_rad, motor1_velocity_rad_s, motor1_torque_nm)"),
])
def test_what_the_simulated_hardware_cannot_serve_is_a_config_error(channel, nodes, message):
    bus = can.Bus(interface="virtual", channel=channel)
    try:
        with pytest.raises(ConfigError) as raised:
            build_single_drive(bus, replace(config(), nodes=validate_nodes(nodes, NODE_MODELS)))
        assert str(raised.value) == message
    finally:
        bus.shutdown()
