"""ForceSensor (CiA 404) against the simulated load cell: REAL32 in N or INTEGER32 in mN."""

from __future__ import annotations

import pytest

import sim.sensors as sensor_nodes
from drivers.force_sensor import ForceSensor, newtons_per_unit
from protocols.datatypes import INTEGER32
from protocols.od import FORCE_SENSOR_EDS_PATH, find_variable, load_od

NODE_ID = 30


@pytest.mark.parametrize("integer", [False, True])
def test_force_and_tare(lockstep_bench, sensor_plant, integer):
    plant = sensor_plant(force_n=12.345)
    _, network, clock = lockstep_bench(
        [sensor_nodes.ForceSensorNode(NODE_ID, integer=integer)], plant)
    od = load_od(FORCE_SENSOR_EDS_PATH, NODE_ID)
    if integer:  # the device option: the master loads the EDS with the same typing
        find_variable(od, 0x6130, 1).data_type = INTEGER32
    sensor = ForceSensor(network, NODE_ID, od)
    sensor.configure()
    clock.add(sensor)
    clock.step()
    assert sensor.read_raw() == sensor.raw_value  # by SDO, the same value as the TPDO's
    assert sensor.fresh
    assert sensor.force_n == pytest.approx(12.345, abs=1e-3 if integer else 1e-5)
    sensor.tare()
    plant.sensors["force_n"] = 20.0
    clock.step()
    assert sensor.force_n == pytest.approx(20.0 - 12.345, abs=2e-3 if integer else 1e-5)


@pytest.mark.parametrize(("unit", "digits", "expected"), [
    (0x00210000, 0, 1.0), (0x00210000, 3, 1e-3), (0xFD210000, 0, 1e-3), (0x03210000, 1, 100.0),
])
def test_cia303_unit_and_decimal_digits(unit, digits, expected):
    assert newtons_per_unit(unit, digits) == pytest.approx(expected)


def test_a_unit_that_is_not_a_force_is_refused():
    with pytest.raises(ValueError, match="0x00010000 is not a force"):
        newtons_per_unit(0x00010000, 0)
