"""Slave-side CANopen engine of one virtual node: NMT, heartbeat producer and consumer, SDO
server, EMCY and PDOs.

The node never reads a clock: its time base `time_ns` is set by whoever runs it (SimBench:
simulated time advanced by SYNC in lock-step, the wall clock in real time). Frames go out
through the `send(cob_id, data)` callable that `attach` installs.

Heartbeat consumer (0x1016 sub n = producer node-ID << 16 | time in ms, CiA 301): a producer
is monitored from its first heartbeat on; silent longer than its time, the node signals
EMCY 0x8130 and loses its connection (`connection_lost`), as it does when the master stops it
(NMT stop) or resets its communication. A device decides what that does (CiA 402: 0x6007).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

import canopen

from protocols import cobid, nmt
from protocols.nmt import NmtCommand, NmtState
from protocols.objects import (
    COMMUNICATION_AREA,
    CONSUMER_HEARTBEAT_TIME,
    PRODUCER_HEARTBEAT_TIME,
    WHOLE_DICTIONARY,
)
from sim.canopen.emcy_producer import EmcyProducer
from sim.canopen.od_store import ObjectStore, Value
from sim.canopen.pdo_engine import PdoEngine
from sim.canopen.sdo_server import SdoServer

Send = Callable[[int, bytes], None]
_NS_PER_MS = 1_000_000
HEARTBEAT_ERROR = 0x8130
"""EMCY code of a heartbeat consumer timeout (CiA 301 'life guard or heartbeat error')."""


@dataclass
class _Consumer:
    """One monitored producer: its timeout, when it was last heard, whether it is lost."""

    timeout_ns: int
    last_ns: int | None = None
    lost: bool = False


def _discard(_cob_id: int, _data: bytes) -> None:
    """Transmit function of a node not yet attached to a bench."""


class SlaveNode:
    """One CANopen slave built from a parsed EDS/DCF.

    Devices hook their behaviour in through `store.on_write` (react to writes at once) and
    `application_reset` (called on NMT reset node, after the dictionary is restored).
    Fault injection: `silent` drops every frame in and out; `heartbeat_enabled` False stops
    only the heartbeat; `sdo_mute` leaves SDO requests unanswered.
    """

    def __init__(self, node_id: int, od: canopen.ObjectDictionary) -> None:
        self.node_id = cobid.check_node_id(node_id)
        self.store = ObjectStore(od, node_id)
        self.state = NmtState.INITIALISING
        self.time_ns = 0
        self.silent = False
        self.heartbeat_enabled = True
        self.sdo_mute = False
        self.application_reset: Callable[[], None] = lambda: None
        self.connection_lost: Callable[[int | None], None] = self._signal_lost
        """Called when the node loses its master: with HEARTBEAT_ERROR after a consumer
        timeout (the EMCY is the slave's), with None on NMT stop or reset communication."""
        self._consumers: dict[int, _Consumer] = {}
        self._transmit: Send = _discard
        self._routes_changed: Callable[[], None] = lambda: None
        self._heartbeat_ns = 0
        self._heartbeat_due_ns = 0
        self.emcy = EmcyProducer(self.store, node_id, self.send)
        self.pdos = PdoEngine(self.store, self.send, self.emcy.signal, self._on_routes_changed)
        self.sdo = SdoServer(self.store, self._sdo_reply)
        self._sdo_tx = cobid.sdo_tx_cob_id(node_id)
        self._sdo_rx = cobid.sdo_rx_cob_id(node_id)
        if self.store.has(PRODUCER_HEARTBEAT_TIME):
            self.store.on_write(PRODUCER_HEARTBEAT_TIME, 0, self._heartbeat_written)
        sub = 1
        while self.store.has(CONSUMER_HEARTBEAT_TIME, sub):
            self.store.on_write(CONSUMER_HEARTBEAT_TIME, sub, self._consumers_written)
            sub += 1

    def attach(self, send: Send, routes_changed: Callable[[], None]) -> None:
        """Connect the node to a bench: its transmit function and route-change callback."""
        self._transmit = send
        self._routes_changed = routes_changed

    def send(self, cob_id: int, data: bytes) -> None:
        """Transmit a frame unless the node has gone silent."""
        if not self.silent:
            self._transmit(cob_id, data)

    def _sdo_reply(self, data: bytes) -> None:
        self.send(self._sdo_tx, data)

    def _on_routes_changed(self) -> None:
        self._routes_changed()

    def routes(self) -> dict[int, Callable[[bytes], None]]:
        """CAN identifier -> handler for the frames this node listens to (SDO, RPDOs, the
        heartbeats it consumes)."""
        routes = self.pdos.routes()
        routes[self._sdo_rx] = self._sdo_request
        for producer in self._consumers:
            routes[cobid.heartbeat_cob_id(producer)] = partial(self._heartbeat_heard, producer)
        return routes

    # --- heartbeat consumer ---------------------------------------------------------------
    def _consumers_written(self, _value: object, _previous: object) -> None:
        self._load_consumers()
        self._routes_changed()

    def _load_consumers(self) -> None:
        """The producers 0x1016 names (node-ID and time both non-zero), none heard yet."""
        consumers = {}
        sub = 1
        while self.store.has(CONSUMER_HEARTBEAT_TIME, sub):
            entry = self.store.integer(CONSUMER_HEARTBEAT_TIME, sub)
            producer, time_ms = entry >> 16 & 0x7F, entry & 0xFFFF
            if producer and time_ms:
                consumers[producer] = _Consumer(time_ms * _NS_PER_MS)
            sub += 1
        self._consumers = consumers

    def _heartbeat_heard(self, producer: int, data: bytes) -> None:
        consumer = self._consumers.get(producer)
        if consumer is not None and len(data) == 1:
            consumer.last_ns = self.time_ns
            consumer.lost = False

    def _check_consumers(self, now_ns: int) -> None:
        for consumer in self._consumers.values():
            if (consumer.last_ns is not None and not consumer.lost
                    and now_ns - consumer.last_ns > consumer.timeout_ns):
                consumer.lost = True
                self.connection_lost(HEARTBEAT_ERROR)

    def _signal_lost(self, error_code: int | None) -> None:
        """A node without a device reaction: the EMCY of a heartbeat timeout only."""
        if error_code is not None:
            self.emcy.signal(error_code)

    def _sdo_request(self, data: bytes) -> None:
        if self.state in (NmtState.PRE_OPERATIONAL, NmtState.OPERATIONAL) and not self.sdo_mute:
            self.sdo.handle(data)

    def boot(self) -> None:
        """Power on: restore the dictionary, send the boot-up frame, enter PRE-OPERATIONAL."""
        self._reset(WHOLE_DICTIONARY)

    def nmt(self, command: NmtCommand) -> None:
        """Act on an NMT command addressed to this node; stop and reset communication lose
        the connection to the master (`connection_lost`)."""
        if command is NmtCommand.RESET_NODE:
            self._reset(WHOLE_DICTIONARY)
        elif command is NmtCommand.RESET_COMMUNICATION:
            self._reset(COMMUNICATION_AREA)
            self.connection_lost(None)
        else:
            was = self.state
            self._enter(nmt.next_state(self.state, command))
            if self.state is NmtState.STOPPED and was is not NmtState.STOPPED:
                self.connection_lost(None)

    def _reset(self, area: tuple[int, int]) -> None:
        self.state = NmtState.INITIALISING
        self.pdos.operational = False
        self.store.reset(*area)
        if area == WHOLE_DICTIONARY:
            self.application_reset()
        self.sdo.reset()
        self._load_consumers()
        self.pdos.load()
        self._start_heartbeat(self._heartbeat_period_ms())
        self.send(cobid.heartbeat_cob_id(self.node_id), nmt.encode_heartbeat(NmtState.BOOTUP))
        self._enter(NmtState.PRE_OPERATIONAL)

    def _enter(self, state: NmtState) -> None:
        was_operational = self.state is NmtState.OPERATIONAL
        self.state = state
        self.emcy.enabled = state in (NmtState.PRE_OPERATIONAL, NmtState.OPERATIONAL)
        operational = state is NmtState.OPERATIONAL
        if operational and not was_operational:
            self.pdos.restart()
        self.pdos.operational = operational
        if operational:
            self.pdos.transmit_events(self.time_ns)

    def _heartbeat_period_ms(self) -> int:
        store = self.store
        return store.integer(PRODUCER_HEARTBEAT_TIME) if store.has(PRODUCER_HEARTBEAT_TIME) else 0

    def _heartbeat_written(self, period_ms: Value, _previous: Value) -> None:
        self._start_heartbeat(int(period_ms))

    def _start_heartbeat(self, period_ms: int) -> None:
        """Produce a heartbeat every `period_ms` (0: none), the first one period from now."""
        self._heartbeat_ns = period_ms * _NS_PER_MS
        self._heartbeat_due_ns = self.time_ns + self._heartbeat_ns

    def tick(self, now_ns: int) -> None:
        """Advance the node's time base: heartbeat produced, producers consumed, event-driven
        TPDOs due by `now_ns`."""
        self.time_ns = now_ns
        period = self._heartbeat_ns
        if period and now_ns >= self._heartbeat_due_ns and self.state is not \
                NmtState.INITIALISING:
            self._heartbeat_due_ns += period
            if self._heartbeat_due_ns <= now_ns:
                self._heartbeat_due_ns = now_ns + period
            if self.heartbeat_enabled:
                self.send(cobid.heartbeat_cob_id(self.node_id), nmt.encode_heartbeat(self.state))
        if self._consumers:
            self._check_consumers(now_ns)
        self.pdos.transmit_events(now_ns)
