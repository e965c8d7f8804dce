"""The master's side of one CAN bus: single-threaded frame pump, SYNC, NMT, heartbeats, EMCY.

One thread does everything: `send` puts a frame on the bus, `poll`/`wait_until` receive and
dispatch frames to one handler per COB-ID (a dict lookup, the hot path). With an in-process
simulated bench, `idle` is the bench's `poll`: it is called whenever the master's own queue is
empty, so the same thread pumps both ends of a python-can `virtual` channel deterministically.
Across processes (`remote`, `socketcan`) `idle` is None and the master blocks on `bus.recv`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from functools import partial

import can

from drivers.errors import (
    BusError,
    BusTimeout,
    CanopenError,
    FrameError,
    HeartbeatLostError,
    NodeStateError,
)
from protocols.cobid import EMCY_BASE, HEARTBEAT_BASE, MAX_NODE_ID, NMT, SYNC
from protocols.emcy import Emcy, decode_emcy
from protocols.frames import DataFrame, frame_channel, message_of
from protocols.nmt import NmtCommand, NmtState, decode_heartbeat, encode_heartbeat, encode_nmt

FrameHandler = Callable[[bytes | bytearray, float], None]
"""Called with a received frame's data and its timestamp (s, the bus's own time base)."""
FrameTap = Callable[[can.Message, bool], None]
"""Called with every frame sent (is_tx True) and received (False), e.g. for the raw trace."""
DataFrameTap = Callable[[DataFrame, bool], None]
"""A FrameTap's form for the frames a bus passes as tuples (protocols.frames)."""
EmcyHandler = Callable[[Emcy, float], None]
"""Called with a decoded emergency message and its timestamp (s)."""
FaultSink = Callable[[CanopenError], None]
"""Takes a fault the network noticed about a node (its driver raises it at its next check)."""

EMCY_SIZE = 8
_TIME_EPSILON_S = 1e-9
"""Slack of the heartbeat's due times against rounding of bench time (s)."""
IDLE_SLICE_S = 1e-3
"""Longest blocking receive between two calls of `idle` while waiting (s)."""


class MasterNetwork:
    """Frame pump, SYNC producer, NMT master and heartbeat consumer on one python-can bus.

    `now_s` is the time base of heartbeat monitoring: simulated seconds in lock-step (the clock
    sets it), wall seconds (time.monotonic) otherwise. `name` names the bus in a BusError
    (an exception of the interface while sending or receiving). With `idle_settles`, `idle`
    pumps everyone else on the bus in lock-step (an in-process simulation): once it has
    nothing to do and nothing is queued, nothing can arrive until the master sends, so a wait
    ends at once instead of at its timeout.

    A node's driver hands the network a fault sink (`report_faults`): boot-up or a heartbeat
    state other than OPERATIONAL from a started node, or a frame on its heartbeat COB-ID that
    is no heartbeat, goes there.

    On a bus that passes standard data frames as tuples (protocols.frames: the direct
    in-process bus), frames are sent and received without a can.Message. The taps see every
    frame all the same: `on_data_frame` gets those tuples as they are, and where it is None
    `on_frame` gets a Message of each; `on_frame` gets every other frame.
    """

    def __init__(self, bus: can.BusABC, *, on_frame: FrameTap | None = None,
                 on_data_frame: DataFrameTap | None = None,
                 idle: Callable[[], int] | None = None,
                 now_s: Callable[[], float] = time.monotonic, name: str = "",
                 idle_settles: bool = False) -> None:
        self.bus = bus
        self.name = name or str(getattr(bus, "channel_info", "the bus"))
        self.on_frame = on_frame
        self.on_data_frame = on_data_frame
        channel = frame_channel(bus)
        self._send_data = None if channel is None else channel.send_data
        self._recv_frame: Callable[[], can.Message | DataFrame | None] = (
            partial(self._receive, 0.0) if channel is None else channel.recv_frame)
        self.idle = idle
        self.idle_settles = idle_settles and idle is not None
        self.now_s = now_s
        self.one_tpdo_per_sync = False
        """True in lock-step: a node sends each TPDO once per SYNC, so a second one in a cycle
        is another sender on its COB-ID (drivers report it as a FrameError)."""
        self.silent_nodes: set[int] = set()
        """Nodes whose TPDOs stopped coming (the clock says so): a teardown sends them
        nothing it would wait for."""
        self._started: set[int] = set()
        self._fault_sinks: dict[int, FaultSink] = {}
        self._heartbeat: tuple[int, float] | None = None
        self._heartbeat_start_s = self._heartbeat_due_s = 0.0
        self._heartbeats = 0
        self.sync_count = 0
        """SYNC frames sent so far: the cycle number of the fresh stamps."""
        self.fresh_count = 0
        """TPDOs counted by `mark_fresh` since the last SYNC."""
        self.frames_received = 0
        self.nmt_states: dict[int, NmtState] = {}
        """Last NMT state each node reported in its boot-up or heartbeat."""
        self.last_heartbeat_s: dict[int, float] = {}
        """When each node's last boot-up or heartbeat arrived (s, on `now_s`)."""
        self.bootups: dict[int, int] = {}
        """Boot-up messages seen per node."""
        self._handlers: dict[int, FrameHandler] = {
            HEARTBEAT_BASE + node_id: partial(self._on_heartbeat, node_id)
            for node_id in range(1, MAX_NODE_ID + 1)}
        self._watched: dict[int, tuple[float, float]] = {}
        self._tx_message = can.Message(is_extended_id=False)

    # --- frames -----------------------------------------------------------------------------
    def send(self, cob_id: int, data: bytes) -> None:
        """Put one 11-bit data frame on the bus (and show it to the taps).

        `data` should be bytes: python-can's virtual bus deep-copies every frame for each
        receiver, and immutable bytes copy about three times faster than a bytearray. On a bus
        that takes tuples (class docstring) no Message is made. Otherwise, without a tap one
        Message is reused (every python-can interface copies or serialises it at once); a tap
        gets a new Message per frame, which it may keep.
        """
        tap = self.on_frame
        if self._send_data is not None:
            if type(data) is not bytes:
                data = bytes(data)
            try:
                timestamp = self._send_data(cob_id, data)
            except Exception as error:  # as in _transmit
                raise BusError(self.name, error) from error
            if tap is not None or self.on_data_frame is not None:
                self._show((timestamp, cob_id, data), True)
            return
        if tap is None:
            msg = self._tx_message
            msg.arbitration_id = cob_id
            msg.dlc = len(data)
            msg.data = data  # type: ignore[assignment]  # python-can annotates bytearray; any bytes-like works (see above)
            self._transmit(msg)
            return
        msg = can.Message(timestamp=time.time(), arbitration_id=cob_id, is_extended_id=False,
                          dlc=len(data), check=False)
        msg.data = data  # type: ignore[assignment]  # as above: bytes, not copied to a bytearray
        self._transmit(msg)
        tap(msg, True)

    def _show(self, frame: DataFrame, is_tx: bool) -> None:
        """A tuple frame to the taps (class docstring)."""
        if self.on_data_frame is not None:
            self.on_data_frame(frame, is_tx)
        elif self.on_frame is not None:
            self.on_frame(message_of(frame), is_tx)

    def _transmit(self, msg: can.Message) -> None:
        try:
            self.bus.send(msg)
        except Exception as error:  # each interface raises its own kinds; all end the run
            raise BusError(self.name, error) from error

    def _receive(self, timeout_s: float) -> can.Message | None:
        try:
            return self.bus.recv(timeout_s)
        except Exception as error:  # as in _transmit: the interface's own exceptions
            raise BusError(self.name, error) from error

    def subscribe(self, cob_id: int, handler: FrameHandler) -> None:
        """Route frames with `cob_id` to `handler` (one per COB-ID: replaces any previous one)."""
        self._handlers[cob_id] = handler

    def unsubscribe(self, cob_id: int) -> None:
        """Stop routing `cob_id`; its frames are then only seen by `on_frame`."""
        self._handlers.pop(cob_id, None)

    def poll(self, timeout_s: float = 0.0) -> int:
        """Dispatch every pending frame, waiting up to `timeout_s` (s) for the first one.

        Returns the number of frames dispatched.
        """
        start = seen = self.frames_received

        def arrived() -> bool:
            return self.frames_received > seen

        while self._pump(arrived, timeout_s if seen == start else 0.0):
            seen = self.frames_received
        return seen - start

    def wait_until(self, predicate: Callable[[], bool], timeout_s: float, what: str) -> None:
        """Dispatch frames until `predicate()` is true; BusTimeout(what) after `timeout_s` (s)."""
        if not self._pump(predicate, timeout_s):
            raise BusTimeout(what, timeout_s)

    def _pump(self, predicate: Callable[[], bool], timeout_s: float) -> bool:
        """Receive and dispatch until predicate() (True) or timeout_s (s) has passed (False).

        The idle hook runs first (in lock-step the other end has work the moment we wait), and
        pending frames are always dispatched, so a zero timeout still drains the queue. The
        timeout counts wall time without progress: it starts again after the idle hook has
        done work (an in-process simulation computing the cycle on a loaded machine is not a
        silent node). The clock is read when the queue is empty and every 64 frames on a busy
        bus.
        """
        if self._heartbeat is not None:
            self._beat()
        if predicate():
            return True
        recv, idle, tap, handlers = self._receive, self.idle, self.on_frame, self._handlers
        recv_frame = self._recv_frame
        shown = tap is not None or self.on_data_frame is not None
        if idle is not None:
            idle()
        deadline = time.monotonic() + timeout_s
        while True:
            msg = recv_frame()
            if msg is None:
                if idle is not None and idle():
                    deadline = time.monotonic() + timeout_s
                    continue
                if self.idle_settles:
                    return False
                remaining = deadline - time.monotonic()
                if remaining <= 0.0:
                    return False
                msg = recv(remaining if idle is None else min(remaining, IDLE_SLICE_S))
                if msg is None:
                    continue
            self.frames_received += 1
            if isinstance(msg, tuple):  # a DataFrame (protocols.frames): no Message built
                if shown:
                    self._show(msg, False)
                handler = handlers.get(msg[1])
                if handler is not None:
                    handler(msg[2], msg[0])
            else:
                if tap is not None:
                    tap(msg, False)
                if not (msg.is_remote_frame or msg.is_error_frame):
                    handler = handlers.get(msg.arbitration_id)
                    if handler is not None:
                        handler(msg.data, msg.timestamp)
            if predicate():
                return True
            if not self.frames_received & 0x3F and time.monotonic() > deadline:
                return False

    # --- SYNC and per-cycle freshness -------------------------------------------------------
    def send_sync(self) -> None:
        """Send one SYNC (no counter byte) and start a new cycle for the fresh stamps."""
        self.sync_count += 1
        self.fresh_count = 0
        self.send(SYNC, b"")
        if self._heartbeat is not None:
            self._beat()

    def mark_fresh(self, stamp: int) -> int:
        """Count a TPDO as fresh in this cycle unless its `stamp` says it already was.

        TPDO handlers keep the returned stamp: `stamp = network.mark_fresh(stamp)`.
        """
        if stamp != self.sync_count:
            self.fresh_count += 1
        return self.sync_count

    def wait_fresh(self, count: int, timeout_s: float) -> None:
        """Wait until `count` distinct TPDOs have arrived since the last SYNC (timeout in s)."""
        if not self._pump(lambda: self.fresh_count >= count, timeout_s):
            raise BusTimeout(f"{count} TPDOs of SYNC cycle {self.sync_count} "
                             f"({self.fresh_count} arrived)", timeout_s)

    # --- NMT, heartbeat, EMCY ---------------------------------------------------------------
    def nmt(self, command: NmtCommand, node_id: int = 0) -> None:
        """Send an NMT command to one node (node_id 0: all nodes)."""
        self.send(NMT, encode_nmt(command, node_id))

    def send_heartbeat(self, node_id: int, state: NmtState = NmtState.OPERATIONAL) -> None:
        """Send one heartbeat of the master's own (for nodes that consume it via 0x1016)."""
        self.send(HEARTBEAT_BASE + node_id, encode_heartbeat(state))

    def produce_heartbeat(self, node_id: int, period_s: float) -> None:
        """From now on produce the master's heartbeat as node `node_id` every `period_s` (s on
        `now_s`: bench time in lock-step, so runs repeat), with the first SYNC or frame wait
        at or after each due time; while the master pumps no frames (hung or killed) none
        goes out, and every drive's consumer stops its drive."""
        self._heartbeat = (node_id, period_s)
        self._heartbeat_start_s = self._heartbeat_due_s = self.now_s()
        self._heartbeats = 0

    def _beat(self) -> None:
        assert self._heartbeat is not None
        now_s = self.now_s()
        if now_s >= self._heartbeat_due_s - _TIME_EPSILON_S:
            node_id, period_s = self._heartbeat
            self.send_heartbeat(node_id)
            # due times are start + n periods (not a running sum), missed ones are skipped
            self._heartbeats = max(self._heartbeats + 1, math.floor(
                (now_s - self._heartbeat_start_s) / period_s + _TIME_EPSILON_S) + 1)
            self._heartbeat_due_s = self._heartbeat_start_s + self._heartbeats * period_s

    def report_faults(self, node_id: int, sink: FaultSink) -> None:
        """Send the faults the network notices about `node_id` to `sink`."""
        self._fault_sinks[node_id] = sink

    def mark_started(self, node_id: int) -> None:
        """The node was told to start: from now on its boot-up (a reset) or a heartbeat
        state other than OPERATIONAL is a fault."""
        self._started.add(node_id)

    def _node_fault(self, node_id: int, error: CanopenError) -> None:
        sink = self._fault_sinks.get(node_id)
        if sink is not None:
            sink(error)

    def _on_heartbeat(self, node_id: int, data: bytes | bytearray, _timestamp_s: float) -> None:
        try:
            state = decode_heartbeat(data)
        except ValueError as error:  # not a heartbeat (wrong length or state): no sign of life
            self._node_fault(node_id, FrameError(node_id, "heartbeat", HEARTBEAT_BASE + node_id,
                                                 data, f"is no heartbeat ({error})"))
            return
        self.nmt_states[node_id] = state
        self.last_heartbeat_s[node_id] = self.now_s()
        if state == NmtState.BOOTUP:
            self.bootups[node_id] = self.bootups.get(node_id, 0) + 1
        if node_id in self._started and state != NmtState.OPERATIONAL:
            self._node_fault(node_id, NodeStateError(
                node_id, "reset itself during the run (boot-up seen)" if state == NmtState.BOOTUP
                else f"left OPERATIONAL during the run (its heartbeat says {state.name})"))

    def watch_heartbeat(self, node_id: int, timeout_s: float) -> None:
        """Monitor a node: `check_heartbeats` raises when it is silent longer than timeout_s."""
        self._watched[node_id] = (timeout_s, self.now_s())

    def unwatch_heartbeat(self, node_id: int) -> None:
        """Stop monitoring a node's heartbeat."""
        self._watched.pop(node_id, None)

    def check_heartbeat(self, node_id: int) -> None:
        """Raise HeartbeatLostError if a watched node has been silent too long (on `now_s`)."""
        watch = self._watched.get(node_id)
        if watch is None:
            return
        timeout_s, since_s = watch
        last_s = self.last_heartbeat_s.get(node_id)
        seen_s = since_s if last_s is None else max(since_s, last_s)
        if self.now_s() - seen_s > timeout_s:
            raise HeartbeatLostError(node_id, last_s, timeout_s)

    def check_heartbeats(self) -> None:
        """Check every watched node (see `check_heartbeat`)."""
        for node_id in self._watched:
            self.check_heartbeat(node_id)

    def subscribe_emcy(self, node_id: int, handler: EmcyHandler) -> None:
        """Route a node's emergency messages, decoded, to `handler`.

        A frame shorter than the 8 bytes of CiA 301 is zero-padded rather than dropped: its
        error code still names a fault.
        """
        def on_emcy(data: bytes | bytearray, timestamp_s: float) -> None:
            handler(decode_emcy(bytes(data[:EMCY_SIZE]).ljust(EMCY_SIZE, b"\0")), timestamp_s)

        self.subscribe(EMCY_BASE + node_id, on_emcy)

