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
from can.typechecking import Channel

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


def built_message(timestamp: float, arbitration_id: int, data: bytes | bytearray, *, dlc: int,
                  is_rx: bool = True, is_extended_id: bool = False,
                  is_remote_frame: bool = False, is_error_frame: bool = False,
                  channel: Channel | None = None, is_fd: bool = False,
                  bitrate_switch: bool = False,
                  error_state_indicator: bool = False) -> can.Message:
    """A can.Message with every field as given and `data` kept as it is (shared, not copied):
    without the checks and the bytearray copy of can.Message's constructor."""
    message = can.Message.__new__(can.Message)
    message.timestamp = timestamp
    message.arbitration_id = arbitration_id
    message.is_extended_id = is_extended_id
    message.is_remote_frame = is_remote_frame
    message.is_error_frame = is_error_frame
    message.channel = channel
    message.dlc = dlc
    message.data = data  # type: ignore[assignment]  # bytes or bytearray, shared on purpose
    message.is_fd = is_fd
    message.is_rx = is_rx
    message.bitrate_switch = bitrate_switch
    message.error_state_indicator = error_state_indicator
    return message


def message_of(frame: DataFrame, *, is_rx: bool = True) -> can.Message:
    """The python-can Message of `frame` (for code that takes Messages), sharing its data."""
    timestamp, cob_id, data = frame
    return built_message(timestamp, cob_id, data, dlc=len(data), is_rx=is_rx)
