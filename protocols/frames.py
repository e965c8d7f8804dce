"""Standard data frames as plain tuples: the copy-free path of an in-process CAN channel.

python-can hands every frame over as a `can.Message`, and a receiver must get its own, since
senders reuse theirs; building one is the largest single cost of a frame on an in-process
bus. A bus that also offers `send_data(cob_id, data) -> timestamp_s` and `recv_frame()`
(`FrameChannel`; bench.direct_bus does) passes a standard 11-bit data frame as one immutable
`(timestamp_s, cob_id, data)` tuple instead, shared by every receiver, and no Message is built
at either end. The master (drivers.network) and the simulated bench (sim.simbench) use that
path where the bus offers it and python-can's Message API everywhere else; what reaches them
is the same frame either way.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import can

DataFrame = tuple[float, int, bytes]
"""(timestamp s, 11-bit COB-ID, data): a standard data frame, never remote, error or FD."""


@runtime_checkable
class FrameChannel(Protocol):
    """A bus that passes standard data frames as `DataFrame` tuples (module docstring)."""

    def send_data(self, cob_id: int, data: bytes) -> float:
        """Put one standard data frame on the bus; returns its timestamp (s)."""
        ...

    def recv_frame(self) -> DataFrame | can.Message | None:
        """The oldest frame received, without waiting: a DataFrame for a standard data frame
        sent with `send_data`, a Message for anything else, None when there is none."""
        ...


def frame_channel(bus: can.BusABC) -> FrameChannel | None:
    """`bus` where it offers the tuple path, else None (use its Message API)."""
    return bus if isinstance(bus, FrameChannel) else None


def message_of(frame: DataFrame, *, is_rx: bool = True) -> can.Message:
    """The python-can Message of `frame` (for code that takes Messages), sharing its data."""
    timestamp, cob_id, data = frame
    message = can.Message.__new__(can.Message)
    message.timestamp = timestamp
    message.arbitration_id = cob_id
    message.is_extended_id = False
    message.is_remote_frame = False
    message.is_error_frame = False
    message.channel = None
    message.dlc = len(data)
    message.data = data  # type: ignore[assignment]  # immutable bytes, shared on purpose
    message.is_fd = False
    message.is_rx = is_rx
    message.bitrate_switch = False
    message.error_state_indicator = False
    return message
