"""A measuring node whose TPDO1 carries one process value on every SYNC (encoder, load cell)."""

from __future__ import annotations

from canopen.objectdictionary import ObjectDictionary

from drivers.canopen_node import CanopenNode, NodeConfig
from drivers.errors import NotReceivedError
from drivers.network import MasterNetwork
from drivers.pdo_config import PdoKind

TPDO_TRANSMISSION = 1  # every SYNC


class SyncSensor(CanopenNode):
    """Maps `value_object` (index, sub) alone into TPDO1, synchronous; `raw_value` is the
    last value received, in device units (NotReceivedError before the first TPDO or
    `read_raw`). Subclasses convert it to SI."""

    def __init__(self, network: MasterNetwork, node_id: int, od: ObjectDictionary,
                 value_object: tuple[int, int], config: NodeConfig | None = None) -> None:
        super().__init__(network, node_id, od, config)
        self.value_object = value_object
        self.tpdo = self.pdo_layout(PdoKind.TPDO, 1, (value_object,), TPDO_TRANSMISSION)
        self.expected_tpdo_cob_ids = (self.tpdo.can_id,)
        self._raw_value: int | float | None = None
        self._unpack = self.tpdo.unpack
        self._stamp = -1
        network.subscribe(self.tpdo.can_id, self._on_tpdo)

    def configure(self) -> None:
        """Wait for the node, configure it in pre-operational, map TPDO1, start it."""
        self.wait_ready()
        self.configure_communication()
        self.map_pdos(PdoKind.TPDO, (self.tpdo,))
        self.start()

    def read_raw(self) -> int | float:
        """Read the process value by SDO (device units), e.g. before PDOs flow."""
        self.check()
        value = self.sdo.read(*self.value_object)
        if not isinstance(value, int | float):
            raise TypeError(f"node {self.node_id}: process value 0x{self.value_object[0]:04X}:"
                            f"{self.value_object[1]:02X} is not a number ({value!r})")
        self._raw_value = value
        return value

    @property
    def raw_value(self) -> int | float:
        """The last process value received (device units)."""
        value = self._raw_value
        if value is None:
            raise NotReceivedError(self.node_id, "process value")
        return value

    @property
    def fresh(self) -> bool:
        """True when the TPDO of the current SYNC cycle has arrived."""
        return self._stamp == self.network.sync_count

    def _on_tpdo(self, data: bytes | bytearray, _timestamp_s: float) -> None:
        if not self.frame_fits(self.tpdo, "TPDO1", data, self._stamp):
            return
        (self._raw_value,) = self._unpack(data)
        self._stamp = self.network.mark_fresh(self._stamp)
