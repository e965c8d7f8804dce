"""Master-side handle on one CANopen slave: readiness, NMT, communication setup, EMCY faults.

Device drivers (CiA 402 drive, encoder, force sensor) build on `CanopenNode` and add their PDO
layouts and device-specific configuration.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass

from canopen.objectdictionary import ObjectDictionary

from drivers.errors import (
    BusTimeout,
    CanopenError,
    DeviceFaultError,
    FrameError,
    NodeMissingError,
    SdoAbortError,
    frame_text,
)
from drivers.network import MasterNetwork
from drivers.pdo_config import PdoKind, configure_pdo, disable_pdo, layout_for
from drivers.sdo_client import SdoClient
from protocols.cobid import EMCY_BASE, check_node_id, sdo_tx_cob_id
from protocols.emcy import Emcy, encode_emcy, error_name
from protocols.nmt import NmtCommand
from protocols.objects import (
    COMMUNICATION_CYCLE_PERIOD,
    CONSUMER_HEARTBEAT_TIME,
    DEVICE_TYPE,
    INTERPOLATION_TIME_PERIOD,
    PRODUCER_HEARTBEAT_TIME,
)
from protocols.od import has_object
from protocols.pdo import PdoLayout

log = logging.getLogger(__name__)

PDOS_PER_KIND = 4

_INTERPOLATION_EXPONENTS = (-3, -4, -5, -6)  # EPOS4 uses -3 (ms); finer only when needed


@dataclass(frozen=True)
class NodeConfig:
    """Communication settings of one node.

    cycle_period_s: SYNC period the node is told (0x1006 in us, else 0x60C2).
    heartbeat_period_s: producer heartbeat 0x1017 (0 switches it off).
    heartbeat_timeout_s: silence after which the master reports the heartbeat lost.
    master_heartbeat: (master node-ID, timeout in s) for the node's consumer 0x1016:01, or None;
        the master must then produce its heartbeat (MasterNetwork.send_heartbeat) more often.
    boot_timeout_s: longest wait for boot-up; sdo_timeout_s: longest wait per SDO response.
    """

    cycle_period_s: float = 1e-3
    heartbeat_period_s: float = 0.1
    heartbeat_timeout_s: float = 0.35
    master_heartbeat: tuple[int, float] | None = None
    boot_timeout_s: float = 2.0
    sdo_timeout_s: float = 0.5


def interpolation_time_period(period_s: float) -> tuple[int, int]:
    """0x60C2 (value, exponent) with value * 10**exponent = period_s (s), value 1..255."""
    for exponent in _INTERPOLATION_EXPONENTS:
        value = round(period_s * 10.0 ** -exponent)
        if 1 <= value <= 0xFF and abs(value * 10.0 ** exponent - period_s) <= 1e-9 * period_s:
            return value, exponent
    raise ValueError(f"cycle period {period_s} s has no 0x60C2 value/exponent form")


class CanopenNode:
    """One CANopen slave seen from the master: SDO client, NMT, heartbeat and EMCY faults.

    Faults are recorded in `fault_history`, the first unresolved one kept in `fault` and
    raised by `check()` (which every command of a driver and every cycle of the clock calls)
    until `clear_fault()`: EMCY frames, and frames the node's protocol does not allow on its
    COB-IDs (`record_fault` with a FrameError: a short PDO, an SDO answer nobody asked for; the
    network's: a reset or NMT state change of the started node, a heartbeat that is none).
    """

    def __init__(self, network: MasterNetwork, node_id: int, od: ObjectDictionary,
                 config: NodeConfig | None = None) -> None:
        self.network = network
        self.node_id = check_node_id(node_id)
        self.od = od
        self.config = config or NodeConfig()
        self.sdo = SdoClient(network, node_id, od, self.config.sdo_timeout_s)
        self.fault: CanopenError | None = None
        self.fault_history: list[CanopenError] = []
        network.subscribe_emcy(node_id, self._on_emcy)
        network.report_faults(node_id, self.record_fault)
        self.sdo.on_unexpected = self._unexpected_sdo_response

    @property
    def produces_heartbeat(self) -> bool:
        """True when the node has 0x1017 and the configuration asks for a heartbeat."""
        return self.config.heartbeat_period_s > 0 and has_object(self.od, PRODUCER_HEARTBEAT_TIME)

    def check(self) -> None:
        """Raise the pending device fault, or HeartbeatLostError if the node fell silent."""
        if self.fault is not None:
            raise self.fault
        self.network.check_heartbeat(self.node_id)

    def clear_fault(self) -> None:
        """Forget the pending fault (after the device has been reset)."""
        self.fault = None

    def record_fault(self, fault: CanopenError) -> None:
        """Keep `fault` in the history and, unless one is pending, as the one `check()`
        raises."""
        self.fault_history.append(fault)
        if self.fault is None:
            self.fault = fault

    def frame_fits(self, layout: PdoLayout, what: str, data: bytes | bytearray,
                   stamp: int) -> bool:
        """True for a frame the TPDO `layout` may carry; one shorter than its mapping, or in
        lock-step a second one in the SYNC cycle (`stamp`: the cycle of the last one), is
        recorded as the node's fault (FrameError) and to be dropped."""
        if len(data) < layout.size:
            problem = f"is {len(data)} bytes, its mapping {layout.size}"
        elif stamp == self.network.sync_count and self.network.one_tpdo_per_sync:
            problem = (f"is the second in SYNC cycle {stamp} (another sender on the "
                       "node's COB-ID?)")
        else:
            return True
        self.record_fault(FrameError(self.node_id, what, layout.can_id, data, problem))
        return False

    def _unexpected_sdo_response(self, data: bytes) -> None:
        self.record_fault(FrameError(self.node_id, "SDO response", sdo_tx_cob_id(self.node_id),
                                     data, "that no request asked for"))

    def wait_ready(self) -> None:
        """Return once the node is up: boot-up or heartbeat seen, or an SDO read of 0x1000
        answered; NodeMissingError after `boot_timeout_s`."""
        network, node_id = self.network, self.node_id
        started = time.monotonic()
        network.poll()
        if node_id in network.nmt_states:
            return
        try:
            self.sdo.upload(DEVICE_TYPE, 0)
            return
        except SdoAbortError:  # aborted by the device: it is up
            return
        except BusTimeout:
            pass
        remaining = self.config.boot_timeout_s - (time.monotonic() - started)
        try:
            network.wait_until(lambda: node_id in network.nmt_states, max(remaining, 0.0),
                               f"boot-up of node {node_id}")
        except BusTimeout:
            raise NodeMissingError(node_id, max(time.monotonic() - started,
                                                self.config.boot_timeout_s)) from None

    def configure_communication(self) -> None:
        """Enter pre-operational; write cycle period and heartbeat settings the OD offers."""
        self.network.nmt(NmtCommand.PRE_OPERATIONAL, self.node_id)
        config, sdo, od = self.config, self.sdo, self.od
        if has_object(od, COMMUNICATION_CYCLE_PERIOD):
            sdo.write(COMMUNICATION_CYCLE_PERIOD, 0, round(config.cycle_period_s * 1e6))
        elif has_object(od, INTERPOLATION_TIME_PERIOD, 1):
            value, exponent = interpolation_time_period(config.cycle_period_s)
            sdo.write(INTERPOLATION_TIME_PERIOD, 1, value)
            sdo.write(INTERPOLATION_TIME_PERIOD, 2, exponent)
        if has_object(od, PRODUCER_HEARTBEAT_TIME):
            sdo.write(PRODUCER_HEARTBEAT_TIME, 0, round(config.heartbeat_period_s * 1e3))
        if config.master_heartbeat is not None:
            master_id, timeout_s = config.master_heartbeat
            if has_object(od, CONSUMER_HEARTBEAT_TIME, 1):
                sdo.write(CONSUMER_HEARTBEAT_TIME, 1, check_node_id(master_id) << 16
                          | round(timeout_s * 1e3))
            else:
                log.warning("node %d has no heartbeat consumer 0x1016: it will not stop by "
                            "itself when the master is lost", self.node_id)

    def pdo_layout(self, kind: PdoKind, n: int, objects: Sequence[tuple[int, int]],
                   transmission_type: int) -> PdoLayout:
        """Layout of PDO `n` mapping `objects`, types from the OD (no bus traffic)."""
        return layout_for(self.sdo, kind, n, objects, transmission_type)

    def map_pdos(self, kind: PdoKind, layouts: Sequence[PdoLayout]) -> None:
        """Write `layouts` into PDOs 1..len(layouts) of `kind` and disable the other PDOs."""
        for n, layout in enumerate(layouts, start=1):
            configure_pdo(self.sdo, kind, n, layout)
        for n in range(len(layouts) + 1, PDOS_PER_KIND + 1):
            if has_object(self.od, kind.comm_index(n), 1):
                disable_pdo(self.sdo, kind, n)

    def start(self) -> None:
        """NMT start (PDOs flow from the next SYNC); watch the heartbeat if one is produced."""
        self.network.nmt(NmtCommand.START, self.node_id)
        self.network.mark_started(self.node_id)
        if self.produces_heartbeat:
            self.network.watch_heartbeat(self.node_id, self.config.heartbeat_timeout_s)

    def _on_emcy(self, emcy: Emcy, _timestamp_s: float) -> None:
        if emcy.error_code == 0:  # "error reset or no error": the device cleared its errors
            return
        frame = frame_text(EMCY_BASE + self.node_id,
                           encode_emcy(emcy.error_code, emcy.error_register, emcy.vendor))
        self.record_fault(DeviceFaultError(self.node_id, emcy.error_code,
                                           error_name(emcy.error_code), frame))
