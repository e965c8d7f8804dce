"""Encoder (CiA 406) against the simulated encoder node: resolution, TPDO on SYNC, wrap-around."""

from __future__ import annotations

import math

import pytest

import sim.sensors as sensor_nodes
from drivers.encoder import Encoder
from drivers.errors import NotReceivedError
from protocols.od import ENCODER_EDS_PATH, load_od

NODE_ID = 20


@pytest.mark.parametrize("signed", [False, True])
def test_angle_follows_the_shaft_through_a_gear_and_through_zero(lockstep_bench, sensor_plant,
                                                                 signed):
    plant = sensor_plant(output_angle_rad=0.0)
    sim, network, clock = lockstep_bench(
        [sensor_nodes.EncoderNode(NODE_ID, signed=signed)], plant)
    # The master keeps the EDS typing (UNSIGNED32) either way: the bytes are the same.
    od = load_od(ENCODER_EDS_PATH, NODE_ID)
    encoder = Encoder(network, NODE_ID, od, counts_per_rev=4000, gear_ratio=2.0)
    encoder.configure()
    clock.add(encoder)
    with pytest.raises(NotReceivedError, match=f"node {NODE_ID}: process value not received"):
        encoder.angle_rad  # noqa: B018 - the read is the test: no value before the first TPDO
    assert sim.device(NODE_ID).node.store.get(0x6001) == 4000
    for angle in (0.0, 1.0, -0.5, -3 * math.pi):
        plant.sensors["output_angle_rad"] = angle
        clock.step()
        assert encoder.fresh
        # 4000 counts per encoder revolution, two encoder revolutions per shaft revolution
        assert encoder.angle_rad == pytest.approx(angle / 2.0, abs=2 * math.pi / 4000)
    assert encoder.counts < 0
