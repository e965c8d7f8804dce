"""NMT commands, heartbeats and the NMT slave state machine."""

import pytest

from protocols.nmt import (
    NmtCommand,
    NmtState,
    decode_heartbeat,
    decode_nmt,
    encode_heartbeat,
    encode_nmt,
    is_addressed,
    next_state,
)


@pytest.mark.parametrize("command", list(NmtCommand))
@pytest.mark.parametrize("node_id", [0, 1, 127])
def test_nmt_round_trip(command: NmtCommand, node_id: int) -> None:
    assert decode_nmt(encode_nmt(command, node_id)) == (command, node_id)


def test_nmt_wire_format() -> None:
    assert encode_nmt(NmtCommand.START, 3) == b"\x01\x03"
    assert encode_nmt(NmtCommand.RESET_COMMUNICATION) == b"\x82\x00"


def test_malformed_nmt_frames_are_refused() -> None:
    with pytest.raises(ValueError, match="2 bytes"):
        decode_nmt(b"\x01")
    with pytest.raises(ValueError, match="unknown NMT command 0x03"):
        decode_nmt(b"\x03\x00")
    with pytest.raises(ValueError, match="node-ID"):
        encode_nmt(NmtCommand.STOP, 128)


@pytest.mark.parametrize("state", list(NmtState))
def test_heartbeat_round_trip(state: NmtState) -> None:
    assert decode_heartbeat(encode_heartbeat(state)) is state


def test_heartbeat_codes() -> None:
    assert encode_heartbeat(NmtState.BOOTUP) == b"\x00"
    assert encode_heartbeat(NmtState.OPERATIONAL) == b"\x05"
    assert decode_heartbeat(b"\x7f") is NmtState.PRE_OPERATIONAL
    assert decode_heartbeat(b"\x84") is NmtState.STOPPED  # node-guarding toggle bit ignored


def test_malformed_heartbeats_are_refused() -> None:
    with pytest.raises(ValueError, match="1 byte"):
        decode_heartbeat(b"")
    with pytest.raises(ValueError, match="unknown NMT state"):
        decode_heartbeat(b"\x06")


def test_addressing() -> None:
    assert is_addressed(0, 5)
    assert is_addressed(5, 5)
    assert not is_addressed(4, 5)


RUNNING = [NmtState.PRE_OPERATIONAL, NmtState.OPERATIONAL, NmtState.STOPPED]


@pytest.mark.parametrize("state", RUNNING)
@pytest.mark.parametrize(
    ("command", "expected"),
    [
        (NmtCommand.START, NmtState.OPERATIONAL),
        (NmtCommand.STOP, NmtState.STOPPED),
        (NmtCommand.PRE_OPERATIONAL, NmtState.PRE_OPERATIONAL),
        (NmtCommand.RESET_NODE, NmtState.INITIALISING),
        (NmtCommand.RESET_COMMUNICATION, NmtState.INITIALISING),
    ],
)
def test_slave_state_machine(state: NmtState, command: NmtCommand, expected: NmtState) -> None:
    assert next_state(state, command) is expected


@pytest.mark.parametrize("command", list(NmtCommand))
def test_initialising_node_ignores_commands(command: NmtCommand) -> None:
    assert next_state(NmtState.INITIALISING, command) is NmtState.INITIALISING
