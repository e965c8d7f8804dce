"""The drivers satisfy the protocols the runtime and the procedures type against."""

from __future__ import annotations

import can

from drivers.cia402 import Cia402Drive
from drivers.drive_config import DriveConfig
from drivers.drive_limits import DriveLimits
from drivers.encoder import Encoder
from drivers.epos import Epos4Drive
from drivers.force_sensor import ForceSensor
from drivers.interfaces import Drive, Driver, Sensor
from drivers.network import MasterNetwork
from drivers.slider import SliderAxis
from drivers.slider_limits import SliderGeometry, SliderLimits
from protocols.od import EPOS4_EDS_PATH, encoder_dictionary, force_sensor_dictionary, load_od
from protocols.units import DriveUnits

UNITS = DriveUnits(4096, 500_000)
LIMITS = DriveLimits((-1.0, 1.0), 10.0, 0.5)


def test_drives_sliders_and_sensors_satisfy_their_protocols(bus_pair):
    network = MasterNetwork(bus_pair[0])
    od = load_od(EPOS4_EDS_PATH, 1)
    plain = Cia402Drive(network, 1, od, UNITS, LIMITS, DriveConfig())
    epos = Epos4Drive(network, 2, load_od(EPOS4_EDS_PATH, 2), UNITS, LIMITS)
    geometry, slider_limits = SliderGeometry(0.008), SliderLimits((0.0, 0.1), 0.01, 0.5)
    slider = SliderAxis(Epos4Drive(network, 3, load_od(EPOS4_EDS_PATH, 3), UNITS,
                                   slider_limits.drive_limits(geometry)),
                        geometry, slider_limits)
    encoder = Encoder(network, 4, encoder_dictionary(4), 2000)
    force = ForceSensor(network, 5, force_sensor_dictionary(5))
    # drivers present values only once the nodes sent them: one TPDO of each first
    for driver in (plain, epos, slider, encoder, force):
        for cob_id in driver.expected_tpdo_cob_ids:
            bus_pair[1].send(can.Message(arbitration_id=cob_id, data=bytes(8),
                                         is_extended_id=False))
    network.poll(0.5)
    for drive in (plain, epos, slider):
        assert isinstance(drive, Drive) and isinstance(drive, Driver)
        assert not isinstance(drive, Sensor)
    for sensor in (encoder, force):
        assert isinstance(sensor, Sensor) and isinstance(sensor, Driver)
        assert not isinstance(sensor, Drive)
