"""Standard data frames as tuples: which buses take them, and their Message when one is
needed."""

from __future__ import annotations

import can
import pytest

from protocols.frames import frame_channel, message_of


def test_a_frames_message_carries_every_field_of_a_standard_data_frame() -> None:
    data = b"\x01\x02\x03"
    message = message_of((12.5, 0x181, data), is_rx=False)
    assert message.data is data  # shared, not copied
    assert (message.timestamp, message.arbitration_id, message.dlc, message.is_rx) == \
        (12.5, 0x181, 3, False)
    assert not (message.is_extended_id or message.is_remote_frame or message.is_error_frame
                or message.is_fd or message.bitrate_switch or message.error_state_indicator)
    assert message.channel is None
    assert message.equals(can.Message(timestamp=12.5, arbitration_id=0x181, data=data,
                                      is_extended_id=False, is_rx=False))


@pytest.mark.parametrize(("interface", "takes_tuples"), [("direct", True), ("virtual", False)])
def test_only_the_direct_bus_takes_tuple_frames(channel: str, interface: str,
                                                takes_tuples: bool) -> None:
    bus = can.Bus(interface=interface, channel=channel)
    try:
        assert (frame_channel(bus) is bus) is takes_tuples
    finally:
        bus.shutdown()
