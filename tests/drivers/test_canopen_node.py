"""CanopenNode: readiness (boot-up or SDO probe), cycle period encoding, EMCY bookkeeping."""

from __future__ import annotations

import can
import pytest

import sim.epos.drive as sim_epos
import sim.plants.free_motor as free_motor
from drivers.canopen_node import CanopenNode, NodeConfig, interpolation_time_period
from drivers.errors import DeviceFaultError
from protocols.emcy import encode_emcy
from protocols.od import EPOS4_EDS_PATH, load_od


@pytest.mark.parametrize(("period_s", "expected"), [
    (1e-3, (1, -3)), (2e-3, (2, -3)), (5e-4, (5, -4)), (2.5e-4, (25, -5)), (0.1, (100, -3)),
])
def test_interpolation_time_period(period_s, expected):
    assert interpolation_time_period(period_s) == expected


def test_interpolation_time_period_refuses_what_0x60c2_cannot_hold():
    with pytest.raises(ValueError, match="0x60C2"):
        interpolation_time_period(1.0)


def node_on_sim(lockstep_bench, config=None):
    sim, network, _ = lockstep_bench([sim_epos.VirtualEpos4(1, 0)],
                                     free_motor.FreeMotorPlant([free_motor.FreeMotorParams()]))
    return sim, network, CanopenNode(network, 1, load_od(EPOS4_EDS_PATH, 1), config)


def test_ready_from_the_boot_up_message(lockstep_bench):
    _, network, node = node_on_sim(lockstep_bench)
    node.wait_ready()
    assert network.bootups == {1: 1}


def test_ready_from_an_sdo_probe_when_the_boot_up_was_missed(lockstep_bench, bus_pair):
    sim, network, node = node_on_sim(lockstep_bench)
    sim.power_on()
    while bus_pair[0].recv(0.0) is not None:  # the master was not listening yet
        pass
    node.wait_ready()
    assert network.bootups == {}


def test_configure_communication_writes_only_what_the_od_has(lockstep_bench):
    sim, _, node = node_on_sim(lockstep_bench, NodeConfig(cycle_period_s=2e-3,
                                                          heartbeat_period_s=0.05,
                                                          master_heartbeat=(127, 0.3)))
    node.wait_ready()
    node.configure_communication()
    store = sim.device(1).node.store
    assert (store.get(0x1006), store.get(0x1017), store.get(0x1016, 1)) == (2000, 50,
                                                                           0x7F012C)


def test_emcy_is_recorded_and_raised_until_cleared_and_error_reset_is_ignored(lockstep_bench,
                                                                              bus_pair):
    _, network, node = node_on_sim(lockstep_bench)
    device = bus_pair[1]  # frames from the device side of the channel
    for code in (0x3210, 0x0000, 0x8130):
        device.send(can.Message(arbitration_id=0x81, data=encode_emcy(code, 0x05),
                                is_extended_id=False))
    network.poll()
    assert [fault.error_code for fault in node.fault_history] == [0x3210, 0x8130]
    with pytest.raises(DeviceFaultError, match=r"device fault 0x3210 \(Overvoltage error\)"):
        node.check()
    node.clear_fault()
    node.check()
