"""A direct in-process CAN bus: python-can interface "direct", what an in-process simulated
run uses.

python-can's `virtual` bus deep-copies every frame for every receiver and hands it over
through a locked Queue, about half of a lock-step cycle's cost. On a direct channel a sent
frame goes straight into a deque per receiver: each receiver gets its own Message, but the
data is shared when it is immutable `bytes` (as every sender of this project sends), so
nothing is copied and no lock is taken. It is still an ordinary `can.BusABC` (registered as
the python-can interface "direct", `can.Bus(interface="direct", channel="bench0")`), so the
drivers, the trace and python-can's tools see an ordinary bus.

Both of this project's ends go one step further where they find it (protocols.frames): a
standard data frame sent with `send_data` travels as one immutable (timestamp, COB-ID, data)
tuple shared by every receiver and read with `recv_frame`, so no Message is built at all;
`recv` turns such a tuple into a Message for any other reader.

Frames are delivered in the order they were sent, to every other bus on the channel (not to
the sender). `recv` with a timeout polls, so a bus may be read from another thread than the
one that sends (deque append and popleft are atomic); a run pumps both ends in one thread.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from typing import Any

import can

from protocols.frames import DataFrame, built_message, message_of

_POLL_S = 100e-6
"""How often a blocking `recv` looks at its queue again (s)."""

_channels: dict[str, list[DirectBus]] = {}
_channels_lock = threading.Lock()


def _delivered(msg: can.Message, timestamp: float) -> can.Message:
    """A receiver's own Message of `msg`, sharing its data when that is immutable bytes."""
    data = msg.data
    return built_message(timestamp, msg.arbitration_id,
                         data if type(data) is bytes else bytes(data), dlc=msg.dlc,
                         is_extended_id=msg.is_extended_id,
                         is_remote_frame=msg.is_remote_frame,
                         is_error_frame=msg.is_error_frame, channel=msg.channel,
                         is_fd=msg.is_fd, bitrate_switch=msg.bitrate_switch,
                         error_state_indicator=msg.error_state_indicator)


class DirectBus(can.BusABC):
    """One bus on the direct channel `channel` (created on first use, by name)."""

    def __init__(self, channel: str, **kwargs: Any) -> None:
        super().__init__(channel=channel, **kwargs)
        self.channel_info = f"direct channel {channel!r}"
        self._name = channel
        self._queue: deque[can.Message | DataFrame] = deque()
        with _channels_lock:
            self._peers = _channels.setdefault(channel, [])
            self._peers.append(self)
        self._receivers: tuple[deque[can.Message | DataFrame], ...] = ()
        self._refresh_receivers()

    def _refresh_receivers(self) -> None:
        for bus in self._peers:
            bus._receivers = tuple(peer._queue for peer in bus._peers if peer is not bus)

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        """Hand `msg` to every other bus on the channel (stamped with the wall clock)."""
        timestamp = time.time()
        for receiver in self._receivers:
            receiver.append(_delivered(msg, timestamp))

    def send_data(self, cob_id: int, data: bytes) -> float:
        """Hand a standard data frame to every other bus on the channel as one shared tuple
        (protocols.frames); returns its timestamp (s, wall clock)."""
        timestamp = time.time()
        frame = (timestamp, cob_id, data if type(data) is bytes else bytes(data))
        for receiver in self._receivers:
            receiver.append(frame)
        return timestamp

    def recv_frame(self) -> can.Message | DataFrame | None:
        """The oldest frame not yet received, without waiting: as it was sent (a DataFrame
        tuple from `send_data`, else a Message); with filters set, `recv(0.0)`'s Message."""
        if self._filters is not None:
            return self.recv(0.0)
        queue = self._queue
        return queue.popleft() if queue else None

    def recv(self, timeout: float | None = None) -> can.Message | None:
        """The oldest frame not yet received that passes the filters; None after `timeout`
        (s) without one (None: wait for ever)."""
        queue, deadline = self._queue, None
        while True:
            while queue:
                item = queue.popleft()
                msg = message_of(item) if isinstance(item, tuple) else item
                if self._filters is None or self._matches_filters(msg):
                    return msg
            if timeout is not None:
                now = time.monotonic()
                deadline = now + timeout if deadline is None else deadline
                if now >= deadline:
                    return None
            time.sleep(_POLL_S)

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        return self.recv(timeout), True

    def shutdown(self) -> None:
        """Leave the channel (the channel ends with its last bus)."""
        with _channels_lock:
            if self in self._peers:
                self._peers.remove(self)
                self._refresh_receivers()
            if not self._peers:
                _channels.pop(self._name, None)
        super().shutdown()
