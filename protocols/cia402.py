"""CiA 402 drive profile: controlword, statusword, the power state machine and the modes.

The slave side (`next_state`) follows the CiA 402 / IEC 61800-7-201 transition table as an
EPOS4 implements it with quick stop option code 6 (0x605A): the drive stays in QUICK STOP
ACTIVE until the master disables voltage (12) or enables operation again (16). The master side
(`controlword_path`) only uses single-step transitions, which every drive accepts.
"""

from collections import deque
from collections.abc import Iterable
from enum import Enum, IntEnum


class Controlword:
    """0x6040 commands (bits 0-3, 7) and bits."""

    SHUTDOWN = 0x06
    SWITCH_ON = 0x07
    ENABLE_OPERATION = 0x0F
    DISABLE_VOLTAGE = 0x00
    QUICK_STOP = 0x02
    DISABLE_OPERATION = 0x07
    FAULT_RESET = 0x80  # acts on the 0 -> 1 edge
    BIT_SWITCH_ON = 0x01
    BIT_ENABLE_VOLTAGE = 0x02
    BIT_QUICK_STOP = 0x04  # active low
    BIT_ENABLE_OPERATION = 0x08
    NEW_SETPOINT = 0x10  # PPM
    HOMING_START = 0x10  # HMM
    CHANGE_SET_IMMEDIATELY = 0x20  # PPM
    RELATIVE = 0x40  # PPM: target position is relative
    HALT = 0x100


class Statusword:
    """0x6041 bits."""

    READY_TO_SWITCH_ON = 0x0001
    SWITCHED_ON = 0x0002
    OPERATION_ENABLED = 0x0004
    FAULT = 0x0008
    VOLTAGE_ENABLED = 0x0010
    QUICK_STOP = 0x0020  # active low: 0 while a quick stop is in progress
    SWITCH_ON_DISABLED = 0x0040
    WARNING = 0x0080
    REMOTE = 0x0200
    TARGET_REACHED = 0x0400
    INTERNAL_LIMIT = 0x0800
    SETPOINT_ACKNOWLEDGE = 0x1000  # PPM
    HOMING_ATTAINED = 0x1000  # HMM
    DRIVE_FOLLOWS = 0x1000  # CSP, CSV, CST: drive follows the command value
    FOLLOWING_ERROR = 0x2000  # PPM, CSP
    HOMING_ERROR = 0x2000  # HMM
    STATE_BITS = 0x006F  # bits 0-3, 5, 6 code the state


class State(Enum):
    """CiA 402 power drive system states."""

    NOT_READY_TO_SWITCH_ON = "not ready to switch on"
    SWITCH_ON_DISABLED = "switch on disabled"
    READY_TO_SWITCH_ON = "ready to switch on"
    SWITCHED_ON = "switched on"
    OPERATION_ENABLED = "operation enabled"
    QUICK_STOP_ACTIVE = "quick stop active"
    FAULT_REACTION_ACTIVE = "fault reaction active"
    FAULT = "fault"


class Mode(IntEnum):
    """0x6060 / 0x6061 modes of operation an EPOS4 supports."""

    PPM = 1  # profile position
    PVM = 3  # profile velocity
    HMM = 6  # homing
    CSP = 8  # cyclic synchronous position
    CSV = 9  # cyclic synchronous velocity
    CST = 10  # cyclic synchronous torque


# Statusword patterns: (state bits masked with 0x4F) or (masked with 0x6F) -> state.
_BY_MASK_4F = {
    0x00: State.NOT_READY_TO_SWITCH_ON,
    0x40: State.SWITCH_ON_DISABLED,
    0x0F: State.FAULT_REACTION_ACTIVE,
    0x08: State.FAULT,
}
_BY_MASK_6F = {
    0x21: State.READY_TO_SWITCH_ON,
    0x23: State.SWITCHED_ON,
    0x27: State.OPERATION_ENABLED,
    0x07: State.QUICK_STOP_ACTIVE,
}
_STATUSWORD = {
    State.NOT_READY_TO_SWITCH_ON: 0x00,
    State.SWITCH_ON_DISABLED: 0x40,
    State.READY_TO_SWITCH_ON: 0x21,
    State.SWITCHED_ON: 0x23,
    State.OPERATION_ENABLED: 0x27,
    State.QUICK_STOP_ACTIVE: 0x07,
    State.FAULT_REACTION_ACTIVE: 0x0F,
    State.FAULT: 0x08,
}


def state_from_statusword(statusword: int) -> State:
    """Drive state coded in a statusword; ValueError if the bits match no state."""
    state = _BY_MASK_4F.get(statusword & 0x4F) or _BY_MASK_6F.get(statusword & 0x6F)
    if state is None:
        raise ValueError(f"statusword 0x{statusword:04X} codes no CiA 402 state")
    return state


def statusword_for(state: State, extra_bits: int = 0) -> int:
    """Statusword of `state` with `extra_bits` (bits 4, 7-15) or-ed in."""
    if extra_bits & Statusword.STATE_BITS:
        raise ValueError(f"extra statusword bits 0x{extra_bits:04X} overlap the state bits")
    return _STATUSWORD[state] | extra_bits


class _Command(Enum):
    DISABLE_VOLTAGE = Controlword.DISABLE_VOLTAGE
    QUICK_STOP = Controlword.QUICK_STOP
    SHUTDOWN = Controlword.SHUTDOWN
    SWITCH_ON = Controlword.SWITCH_ON  # also "disable operation"
    ENABLE_OPERATION = Controlword.ENABLE_OPERATION
    NONE = None  # bit 7 set: fault reset, which only acts in FAULT


def _command(controlword: int) -> _Command:
    """Device control command of bits 0-3 and 7; disable voltage and quick stop win always."""
    if not controlword & Controlword.BIT_ENABLE_VOLTAGE:
        return _Command.DISABLE_VOLTAGE
    if not controlword & Controlword.BIT_QUICK_STOP:
        return _Command.QUICK_STOP
    if controlword & Controlword.FAULT_RESET:
        return _Command.NONE
    if not controlword & Controlword.BIT_SWITCH_ON:
        return _Command.SHUTDOWN
    if not controlword & Controlword.BIT_ENABLE_OPERATION:
        return _Command.SWITCH_ON
    return _Command.ENABLE_OPERATION


_SINGLE_STEP = {  # CiA 402 transition number in the comment
    (State.SWITCH_ON_DISABLED, _Command.SHUTDOWN): State.READY_TO_SWITCH_ON,  # 2
    (State.READY_TO_SWITCH_ON, _Command.SWITCH_ON): State.SWITCHED_ON,  # 3
    (State.SWITCHED_ON, _Command.ENABLE_OPERATION): State.OPERATION_ENABLED,  # 4
    (State.OPERATION_ENABLED, _Command.SWITCH_ON): State.SWITCHED_ON,  # 5
    (State.SWITCHED_ON, _Command.SHUTDOWN): State.READY_TO_SWITCH_ON,  # 6
    (State.READY_TO_SWITCH_ON, _Command.DISABLE_VOLTAGE): State.SWITCH_ON_DISABLED,  # 7
    (State.READY_TO_SWITCH_ON, _Command.QUICK_STOP): State.SWITCH_ON_DISABLED,  # 7
    (State.OPERATION_ENABLED, _Command.SHUTDOWN): State.READY_TO_SWITCH_ON,  # 8
    (State.OPERATION_ENABLED, _Command.DISABLE_VOLTAGE): State.SWITCH_ON_DISABLED,  # 9
    (State.SWITCHED_ON, _Command.DISABLE_VOLTAGE): State.SWITCH_ON_DISABLED,  # 10
    (State.SWITCHED_ON, _Command.QUICK_STOP): State.SWITCH_ON_DISABLED,  # 10
    (State.OPERATION_ENABLED, _Command.QUICK_STOP): State.QUICK_STOP_ACTIVE,  # 11
    (State.QUICK_STOP_ACTIVE, _Command.DISABLE_VOLTAGE): State.SWITCH_ON_DISABLED,  # 12
    (State.QUICK_STOP_ACTIVE, _Command.ENABLE_OPERATION): State.OPERATION_ENABLED,  # 16
}
_TRANSITIONS = {
    **_SINGLE_STEP,
    (State.READY_TO_SWITCH_ON, _Command.ENABLE_OPERATION): State.OPERATION_ENABLED,  # 3 + 4
}


def next_state(
    state: State, controlword: int, previous_controlword: int, *, fault: bool = False
) -> State:
    """Slave-side state after receiving `controlword` (`previous_controlword` was in force).

    fault: a fault condition is present. It starts the fault reaction (13) from any state,
    and keeps the drive in FAULT however the master resets it.
    Automatic transitions: NOT READY TO SWITCH ON -> SWITCH ON DISABLED (1) and FAULT
    REACTION ACTIVE -> FAULT (14); call next_state once the self test or reaction is done.
    Fault reset (15) acts on the 0 -> 1 edge of bit 7 only.
    """
    if state is State.FAULT_REACTION_ACTIVE:
        return State.FAULT
    if fault:
        return State.FAULT if state is State.FAULT else State.FAULT_REACTION_ACTIVE
    if state is State.NOT_READY_TO_SWITCH_ON:
        return State.SWITCH_ON_DISABLED
    if state is State.FAULT:
        rising = controlword & ~previous_controlword & Controlword.FAULT_RESET
        return State.SWITCH_ON_DISABLED if rising else State.FAULT
    return _TRANSITIONS.get((state, _command(controlword)), state)


def _shortest_paths() -> dict[tuple[State, State], list[int]]:
    """Breadth-first search over the single-step transitions, from every state."""
    edges: dict[State, list[tuple[list[int], State]]] = {state: [] for state in State}
    for (source, command), target in _SINGLE_STEP.items():
        edges[source].append(([command.value], target))
    # Fault reset (15): bit 7 low, then high, so the device sees the 0 -> 1 edge.
    fault_reset = [Controlword.DISABLE_VOLTAGE, Controlword.FAULT_RESET]
    edges[State.FAULT].append((fault_reset, State.SWITCH_ON_DISABLED))
    paths: dict[tuple[State, State], list[int]] = {}
    for start in State:
        found: dict[State, list[int]] = {start: []}
        queue = deque([start])
        while queue:
            here = queue.popleft()
            for words, there in edges[here]:
                if there not in found:
                    found[there] = found[here] + words
                    queue.append(there)
        paths.update({(start, end): path for end, path in found.items()})
    return paths


_PATHS = _shortest_paths()


def controlword_path(from_state: State, to_state: State) -> list[int]:
    """Controlwords the master writes, in order, to take a drive from one state to another.

    Send each word once the drive has acted on the one before: the state it leads to is
    next_state(state, word, previous word). Out of FAULT the path starts 0x00, 0x80 (no state
    change, then fault reset on the edge of bit 7).
    ValueError for targets no controlword reaches (NOT READY, FAULT REACTION, FAULT) and for
    FAULT REACTION ACTIVE as start (wait for FAULT).
    """
    try:
        return list(_PATHS[(from_state, to_state)])
    except KeyError:
        raise ValueError(f"no controlword path from {from_state.value} to {to_state.value}") \
            from None


def supported_modes_bits(modes: Iterable[Mode]) -> int:
    """0x6502 supported drive modes value: bit (mode - 1) set for each of modes 1..10."""
    return sum({1 << (Mode(mode) - 1) for mode in modes})


def modes_from_bits(bits: int) -> frozenset[Mode]:
    """Modes of `Mode` flagged in a 0x6502 value (other bits ignored)."""
    return frozenset(mode for mode in Mode if bits & (1 << (mode - 1)))
