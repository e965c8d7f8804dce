"""CiA 406 encoder: position value 0x6004 in TPDO1 on every SYNC, converted to an angle in rad."""

from __future__ import annotations

import math

from canopen.objectdictionary import ObjectDictionary

from drivers.canopen_node import NodeConfig
from drivers.network import MasterNetwork
from drivers.sync_sensor import SyncSensor
from protocols.datatypes import UNSIGNED32
from protocols.objects import MEASURING_UNITS_PER_REVOLUTION, POSITION_VALUE
from protocols.od import find_variable

_WRAP = 1 << 32


class Encoder(SyncSensor):
    """Angle of the shaft an encoder watches through a gear.

    counts_per_rev: counts per encoder revolution (quadrature counts for an incremental one);
    gear_ratio: encoder revolutions per revolution of the watched shaft. `configure()` sets
    the measuring units per revolution 0x6001 to counts_per_rev when the node lets it. An
    UNSIGNED32 position value is read as two's complement, so the angle is continuous
    through zero.
    """

    def __init__(self, network: MasterNetwork, node_id: int, od: ObjectDictionary,
                 counts_per_rev: int, gear_ratio: float = 1.0,
                 config: NodeConfig | None = None) -> None:
        super().__init__(network, node_id, od, (POSITION_VALUE, 0), config)
        if counts_per_rev <= 0 or gear_ratio == 0:
            raise ValueError(f"encoder needs counts_per_rev > 0 and a gear ratio, got "
                             f"{counts_per_rev}, {gear_ratio}")
        self.counts_per_rev = counts_per_rev
        self.rad_per_count = 2 * math.pi / (counts_per_rev * gear_ratio)
        self._unsigned = self.tpdo.entries[0].data_type == UNSIGNED32

    def configure(self) -> None:
        """Set the resolution 0x6001 if writable, then configure and start (see SyncSensor)."""
        self.wait_ready()
        resolution = find_variable(self.od, MEASURING_UNITS_PER_REVOLUTION)
        if resolution is not None and resolution.writable:
            self.sdo.write(MEASURING_UNITS_PER_REVOLUTION, 0, self.counts_per_rev)
        super().configure()

    @property
    def counts(self) -> int:
        """Last position value received, as a signed count."""
        counts = int(self.raw_value)
        return counts - _WRAP if self._unsigned and counts >= _WRAP // 2 else counts

    @property
    def angle_rad(self) -> float:
        """Angle of the watched shaft (rad)."""
        return self.counts * self.rad_per_count
