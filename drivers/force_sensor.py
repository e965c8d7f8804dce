"""CiA 404 force sensor (load-cell amplifier): analogue input process value in TPDO1 on SYNC.

Object 0x6130:01 "AI input process value", typed by the node's OD: REAL32 in the physical unit
0x6131:01, or an integer in that unit times 10^-d with d = 0x6132:01 decimal digits. The unit
follows CiA 303-2: byte 2 is the unit (0x21 newton), byte 3 the signed power-of-ten prefix
(0x00210000 = N, 0xFD210000 = mN). `configure()` reads both when the OD has them; without
them a REAL32 is taken in N and an integer in mN.
"""

from __future__ import annotations

from canopen.objectdictionary import ObjectDictionary

from drivers.canopen_node import NodeConfig
from drivers.network import MasterNetwork
from drivers.sync_sensor import SyncSensor
from protocols.datatypes import FLOAT_TYPES
from protocols.objects import AI_DECIMAL_DIGITS, AI_PHYSICAL_UNIT, AI_PROCESS_VALUE
from protocols.od import has_object

NEWTON = 0x21
DEFAULT_INTEGER_DIGITS = 3  # mN


def newtons_per_unit(unit_code: int, decimal_digits: int) -> float:
    """N per count of a process value in CiA 303-2 unit `unit_code` with `decimal_digits`."""
    if (unit_code >> 16) & 0xFF != NEWTON:
        raise ValueError(f"process value unit 0x{unit_code:08X} is not a force (newton)")
    prefix = (unit_code >> 24) - 0x100 if unit_code >> 31 else unit_code >> 24
    return 10.0 ** (prefix - decimal_digits)


class ForceSensor(SyncSensor):
    """Force on an in-line load cell (N), with a tare offset."""

    def __init__(self, network: MasterNetwork, node_id: int, od: ObjectDictionary,
                 config: NodeConfig | None = None) -> None:
        super().__init__(network, node_id, od, AI_PROCESS_VALUE, config)
        self._real = self.tpdo.entries[0].data_type in FLOAT_TYPES
        self._default_digits = 0 if self._real else DEFAULT_INTEGER_DIGITS
        self.newtons_per_unit = newtons_per_unit(NEWTON << 16, self._default_digits)
        self.offset_n = 0.0

    def configure(self) -> None:
        """Configure and start the node (see SyncSensor); read its unit and decimal digits."""
        super().configure()
        unit = NEWTON << 16
        if has_object(self.od, *AI_PHYSICAL_UNIT):
            unit = int(self.sdo.read(*AI_PHYSICAL_UNIT))
        digits = self._default_digits
        if not self._real and has_object(self.od, *AI_DECIMAL_DIGITS):
            digits = int(self.sdo.read(*AI_DECIMAL_DIGITS))
        self.newtons_per_unit = newtons_per_unit(unit, digits)

    @property
    def force_n(self) -> float:
        """Last force received minus the tare offset (N)."""
        return self.raw_value * self.newtons_per_unit - self.offset_n

    def tare(self) -> None:
        """Take the force now measured as zero (e.g. with the sensor unloaded)."""
        self.offset_n += self.force_n
