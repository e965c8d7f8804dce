"""CiA 301 network management: NMT commands, heartbeat codes and the NMT slave state machine."""

from enum import IntEnum


class NmtCommand(IntEnum):
    """NMT command specifier (byte 0 of a frame on COB-ID 0x000)."""

    START = 0x01
    STOP = 0x02
    PRE_OPERATIONAL = 0x80
    RESET_NODE = 0x81
    RESET_COMMUNICATION = 0x82


class NmtState(IntEnum):
    """NMT state as coded in heartbeat frames (0x700+id); a boot-up frame carries 0x00."""

    INITIALISING = 0x00
    BOOTUP = 0x00
    STOPPED = 0x04
    OPERATIONAL = 0x05
    PRE_OPERATIONAL = 0x7F


_AFTER_COMMAND = {
    NmtCommand.START: NmtState.OPERATIONAL,
    NmtCommand.STOP: NmtState.STOPPED,
    NmtCommand.PRE_OPERATIONAL: NmtState.PRE_OPERATIONAL,
    NmtCommand.RESET_NODE: NmtState.INITIALISING,
    NmtCommand.RESET_COMMUNICATION: NmtState.INITIALISING,
}


def encode_nmt(command: NmtCommand, node_id: int = 0) -> bytes:
    """Two-byte NMT frame; node_id 0 addresses every node."""
    if not 0 <= node_id <= 127:
        raise ValueError(f"NMT node-ID {node_id} outside 0..127")
    return bytes((NmtCommand(command), node_id))


def decode_nmt(data: bytes) -> tuple[NmtCommand, int]:
    """(command, node_id) of an NMT frame; ValueError for a malformed frame."""
    if len(data) != 2:
        raise ValueError(f"NMT frame must be 2 bytes, got {len(data)}")
    try:
        return NmtCommand(data[0]), data[1]
    except ValueError:
        raise ValueError(f"unknown NMT command 0x{data[0]:02X}") from None


def encode_heartbeat(state: NmtState) -> bytes:
    """One-byte heartbeat (or boot-up, state 0x00) frame."""
    return bytes((NmtState(state),))


def decode_heartbeat(data: bytes | bytearray) -> NmtState:
    """State of a heartbeat frame; bit 7 (node-guarding toggle) is ignored."""
    if len(data) != 1:
        raise ValueError(f"heartbeat frame must be 1 byte, got {len(data)}")
    try:
        return NmtState(data[0] & 0x7F)
    except ValueError:
        raise ValueError(f"unknown NMT state 0x{data[0]:02X}") from None


def is_addressed(node_id: int, own_node_id: int) -> bool:
    """True when an NMT frame for `node_id` (0 = broadcast) concerns node `own_node_id`."""
    return node_id in (0, own_node_id)


def next_state(state: NmtState, command: NmtCommand) -> NmtState:
    """NMT slave state after `command` (CiA 301 fig. 48).

    Start, stop and enter pre-operational act from pre-operational, operational and stopped;
    both resets lead to INITIALISING, after which the node sends its boot-up frame and enters
    PRE_OPERATIONAL by itself. While initialising a node ignores commands.
    """
    if state == NmtState.INITIALISING:
        return state
    return _AFTER_COMMAND[NmtCommand(command)]
