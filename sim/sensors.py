"""Measuring nodes of the simulated benches: a CiA 406 encoder and a CiA 404 force sensor.

Both read one plant sensor (`Plant.read_sensor(name)`, SI) at the end of every cycle and send
it in TPDO1 on SYNC (the EDS defaults). Their dictionaries are the EDS files in
protocols/data; the master must load the same file with the same value-type option
(`encoder_dictionary`, `force_sensor_dictionary`).
"""

from __future__ import annotations

import math
from pathlib import Path

from protocols.objects import (
    AI_DECIMAL_DIGITS,
    AI_PROCESS_VALUE,
    MEASURING_UNITS_PER_REVOLUTION,
    OPERATING_PARAMETERS,
    POSITION_VALUE,
    PRESET_VALUE,
)
from protocols.od import (
    ENCODER_EDS_PATH,
    FORCE_SENSOR_EDS_PATH,
    encoder_dictionary,
    force_sensor_dictionary,
)
from sim.canopen.od_store import Value, integer
from sim.canopen.slave import SlaveNode
from sim.plant import Plant
from sim.virtual_device import VirtualDevice

_U32 = 1 << 32
_I32_MAX = (1 << 31) - 1


class _SensorNode(VirtualDevice):
    """A node that reads plant sensor `sensor` once per cycle."""

    def __init__(self, node: SlaveNode, sensor: str) -> None:
        super().__init__(node)
        self.sensor = sensor
        self._read = self._unbound

    def _unbound(self, name: str) -> float:
        raise RuntimeError(f"node {self.node.node_id}: not bound to a plant, no {name!r}")

    def bind(self, plant: Plant) -> None:
        """Check the plant has the sensor and keep its reader."""
        plant.read_sensor(self.sensor)
        self._read = plant.read_sensor


class EncoderNode(_SensorNode):
    """CiA 406 incremental encoder on the plant angle `sensor` (rad).

    0x6004 position value (counts, UNSIGNED32 wrapping modulo 2^32, or INTEGER32 when
    `signed`) = angle * gear_ratio * 0x6001 / 2 pi, negated when 0x6000 bit 0 is set, counted
    from 0 at power-on; writing 0x6003 makes the current position read the preset value.
    counts_per_rev: stored value of 0x6001 (None keeps the EDS default, 2000).
    gear_ratio: encoder revolutions per revolution of the sensed angle.
    """

    kind = "encoder"

    def __init__(self, node_id: int, sensor: str = "output_angle_rad", *,
                 od_path: str | Path = ENCODER_EDS_PATH, counts_per_rev: int | None = None,
                 gear_ratio: float = 1.0, signed: bool = False) -> None:
        od = encoder_dictionary(node_id, signed=signed, od_path=od_path)
        super().__init__(SlaveNode(node_id, od), sensor)
        self.signed = signed
        self._revs_per_rad = gear_ratio / (2.0 * math.pi)
        store = self.node.store
        if counts_per_rev is not None:
            store.commission(MEASURING_UNITS_PER_REVOLUTION, 0, counts_per_rev)
        self._slot = store.entry(POSITION_VALUE, 0).slot
        self._units_slot = store.entry(MEASURING_UNITS_PER_REVOLUTION, 0).slot
        self._direction_slot = store.entry(OPERATING_PARAMETERS, 0).slot
        self._offset_counts = 0
        store.on_write(PRESET_VALUE, 0, self._preset_written)
        self.node.application_reset = self._power_on

    def _raw_counts(self) -> int:
        store = self.node.store
        counts = round(self._read(self.sensor) * self._revs_per_rad
                       * store.integer_at(self._units_slot))
        return -counts if store.integer_at(self._direction_slot) & 1 else counts

    def _power_on(self) -> None:
        self._offset_counts = -self._raw_counts()
        self.end_cycle()

    def _preset_written(self, preset: Value, _previous: Value) -> None:
        self._offset_counts = integer(preset) - self._raw_counts()
        self.end_cycle()

    def end_cycle(self) -> None:
        """0x6004 from the plant angle."""
        counts = (self._raw_counts() + self._offset_counts) % _U32
        if self.signed and counts > _I32_MAX:
            counts -= _U32
        self.node.store.values[self._slot] = counts


class ForceSensorNode(_SensorNode):
    """CiA 404 force sensor on the plant force `sensor` (N).

    0x6130:01 AI input process value: REAL32 in N, or with `integer` INTEGER32 in units of
    10^-d N, d = 0x6132:01 decimal digits (default 3, i.e. mN), saturating at the type range.
    """

    kind = "force_sensor"

    def __init__(self, node_id: int, sensor: str = "force_n", *,
                 od_path: str | Path = FORCE_SENSOR_EDS_PATH, integer: bool = False) -> None:
        od = force_sensor_dictionary(node_id, integer=integer, od_path=od_path)
        super().__init__(SlaveNode(node_id, od), sensor)
        self.integer = integer
        store = self.node.store
        self._slot = store.entry(*AI_PROCESS_VALUE).slot
        self._digits_slot = store.entry(*AI_DECIMAL_DIGITS).slot
        store.commission(*AI_PROCESS_VALUE, 0 if integer else 0.0)
        self.node.application_reset = self.end_cycle

    def end_cycle(self) -> None:
        """0x6130:01 from the plant force."""
        force_n = self._read(self.sensor)
        store = self.node.store
        values = store.values
        if self.integer:
            scaled = round(force_n * 10 ** store.integer_at(self._digits_slot))
            values[self._slot] = max(-_I32_MAX - 1, min(_I32_MAX, scaled))
        else:
            values[self._slot] = force_n
