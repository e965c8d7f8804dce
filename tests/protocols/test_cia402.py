"""CiA 402 state machine, both sides."""

import pytest
from hypothesis import given
from hypothesis import strategies as st

from protocols.cia402 import (
    Controlword,
    Mode,
    State,
    Statusword,
    controlword_path,
    modes_from_bits,
    next_state,
    state_from_statusword,
    statusword_for,
    supported_modes_bits,
)

S = State
CW = Controlword


@pytest.mark.parametrize(
    ("statusword", "state"),
    [  # CiA 402 table 30 patterns, with don't-care bits set both ways
        (0x0000, S.NOT_READY_TO_SWITCH_ON),
        (0x0010, S.NOT_READY_TO_SWITCH_ON),
        (0x0040, S.SWITCH_ON_DISABLED),
        (0x0250, S.SWITCH_ON_DISABLED),
        (0x0021, S.READY_TO_SWITCH_ON),
        (0x0231, S.READY_TO_SWITCH_ON),
        (0x0023, S.SWITCHED_ON),
        (0x0027, S.OPERATION_ENABLED),
        (0x1637, S.OPERATION_ENABLED),
        (0x0007, S.QUICK_STOP_ACTIVE),
        (0x000F, S.FAULT_REACTION_ACTIVE),
        (0x002F, S.FAULT_REACTION_ACTIVE),
        (0x0008, S.FAULT),
        (0x0228, S.FAULT),
    ],
)
def test_state_from_statusword(statusword: int, state: State) -> None:
    assert state_from_statusword(statusword) is state


def test_statusword_without_a_state_is_refused() -> None:
    with pytest.raises(ValueError, match="0x0001"):
        state_from_statusword(0x0001)


@given(st.sampled_from(list(State)), st.integers(0, 0xFFFF))
def test_statusword_for_round_trips(state: State, extra: int) -> None:
    extra &= ~Statusword.STATE_BITS
    statusword = statusword_for(state, extra)
    assert statusword & extra == extra
    assert state_from_statusword(statusword) is state


def test_statusword_for_refuses_state_bits() -> None:
    with pytest.raises(ValueError, match="overlap"):
        statusword_for(S.FAULT, Statusword.OPERATION_ENABLED)
    sw = statusword_for(S.OPERATION_ENABLED, Statusword.VOLTAGE_ENABLED | Statusword.REMOTE)
    assert sw == 0x0237


@pytest.mark.parametrize(
    ("number", "state", "controlword", "expected"),
    [
        (2, S.SWITCH_ON_DISABLED, CW.SHUTDOWN, S.READY_TO_SWITCH_ON),
        (3, S.READY_TO_SWITCH_ON, CW.SWITCH_ON, S.SWITCHED_ON),
        (4, S.SWITCHED_ON, CW.ENABLE_OPERATION, S.OPERATION_ENABLED),
        (5, S.OPERATION_ENABLED, CW.DISABLE_OPERATION, S.SWITCHED_ON),
        (6, S.SWITCHED_ON, CW.SHUTDOWN, S.READY_TO_SWITCH_ON),
        (7, S.READY_TO_SWITCH_ON, CW.DISABLE_VOLTAGE, S.SWITCH_ON_DISABLED),
        (7, S.READY_TO_SWITCH_ON, CW.QUICK_STOP, S.SWITCH_ON_DISABLED),
        (8, S.OPERATION_ENABLED, CW.SHUTDOWN, S.READY_TO_SWITCH_ON),
        (9, S.OPERATION_ENABLED, CW.DISABLE_VOLTAGE, S.SWITCH_ON_DISABLED),
        (10, S.SWITCHED_ON, CW.DISABLE_VOLTAGE, S.SWITCH_ON_DISABLED),
        (10, S.SWITCHED_ON, CW.QUICK_STOP, S.SWITCH_ON_DISABLED),
        (11, S.OPERATION_ENABLED, CW.QUICK_STOP, S.QUICK_STOP_ACTIVE),
        (12, S.QUICK_STOP_ACTIVE, CW.DISABLE_VOLTAGE, S.SWITCH_ON_DISABLED),
        (16, S.QUICK_STOP_ACTIVE, CW.ENABLE_OPERATION, S.OPERATION_ENABLED),
        (34, S.READY_TO_SWITCH_ON, CW.ENABLE_OPERATION, S.OPERATION_ENABLED),  # 3 + 4
    ],
)
def test_transitions(number: int, state: State, controlword: int, expected: State) -> None:
    assert next_state(state, controlword, 0x00) is expected, f"transition {number}"


@pytest.mark.parametrize(
    ("state", "controlword"),
    [
        (S.SWITCH_ON_DISABLED, CW.SWITCH_ON),
        (S.SWITCH_ON_DISABLED, CW.ENABLE_OPERATION),
        (S.SWITCH_ON_DISABLED, CW.QUICK_STOP),
        (S.SWITCHED_ON, CW.SWITCH_ON),
        (S.OPERATION_ENABLED, CW.ENABLE_OPERATION | CW.NEW_SETPOINT | CW.HALT),
        (S.QUICK_STOP_ACTIVE, CW.QUICK_STOP),
        (S.QUICK_STOP_ACTIVE, CW.SHUTDOWN),
        (S.OPERATION_ENABLED, CW.ENABLE_OPERATION | CW.FAULT_RESET),
    ],
)
def test_commands_without_a_transition_keep_the_state(state: State, controlword: int) -> None:
    assert next_state(state, controlword, controlword) is state


def test_quick_stop_and_disable_voltage_ignore_bit_7() -> None:
    assert next_state(S.OPERATION_ENABLED, 0x82, 0x0F) is S.QUICK_STOP_ACTIVE
    assert next_state(S.OPERATION_ENABLED, 0x80, 0x0F) is S.SWITCH_ON_DISABLED


def test_automatic_transitions() -> None:
    assert next_state(S.NOT_READY_TO_SWITCH_ON, 0x00, 0x00) is S.SWITCH_ON_DISABLED  # 1
    assert next_state(S.FAULT_REACTION_ACTIVE, 0x80, 0x00) is S.FAULT  # 14


@pytest.mark.parametrize("state", [s for s in State if s is not S.FAULT_REACTION_ACTIVE])
def test_fault_starts_the_fault_reaction(state: State) -> None:
    expected = S.FAULT if state is S.FAULT else S.FAULT_REACTION_ACTIVE
    assert next_state(state, CW.ENABLE_OPERATION, CW.ENABLE_OPERATION, fault=True) is expected


def test_fault_reset_acts_on_the_rising_edge_only() -> None:
    assert next_state(S.FAULT, CW.FAULT_RESET, 0x00) is S.SWITCH_ON_DISABLED  # 15
    assert next_state(S.FAULT, CW.FAULT_RESET | CW.SHUTDOWN, CW.SHUTDOWN) is S.SWITCH_ON_DISABLED
    assert next_state(S.FAULT, CW.FAULT_RESET, CW.FAULT_RESET) is S.FAULT
    assert next_state(S.FAULT, 0x00, CW.FAULT_RESET) is S.FAULT
    assert next_state(S.FAULT, CW.SHUTDOWN, 0x00) is S.FAULT
    assert next_state(S.FAULT, CW.FAULT_RESET, 0x00, fault=True) is S.FAULT


@pytest.mark.parametrize(
    ("start", "target", "words"),
    [
        (S.SWITCH_ON_DISABLED, S.OPERATION_ENABLED, [0x06, 0x07, 0x0F]),
        (S.OPERATION_ENABLED, S.SWITCH_ON_DISABLED, [0x00]),
        (S.OPERATION_ENABLED, S.QUICK_STOP_ACTIVE, [0x02]),
        (S.OPERATION_ENABLED, S.SWITCHED_ON, [0x07]),
        (S.QUICK_STOP_ACTIVE, S.OPERATION_ENABLED, [0x0F]),
        (S.FAULT, S.SWITCH_ON_DISABLED, [0x00, 0x80]),
        (S.FAULT, S.OPERATION_ENABLED, [0x00, 0x80, 0x06, 0x07, 0x0F]),
        (S.SWITCHED_ON, S.SWITCHED_ON, []),
    ],
)
def test_controlword_path(start: State, target: State, words: list[int]) -> None:
    assert controlword_path(start, target) == words


REACHABLE = [S.SWITCH_ON_DISABLED, S.READY_TO_SWITCH_ON, S.SWITCHED_ON, S.OPERATION_ENABLED,
             S.QUICK_STOP_ACTIVE]


@pytest.mark.parametrize("start", [*REACHABLE, S.FAULT])
@pytest.mark.parametrize("target", REACHABLE)
def test_paths_drive_the_slave_state_machine_to_the_target(start: State, target: State) -> None:
    state, previous = start, CW.ENABLE_OPERATION
    for word in controlword_path(start, target):
        state, previous = next_state(state, word, previous), word
    assert state is target


@pytest.mark.parametrize(
    ("start", "target"),
    [
        (S.OPERATION_ENABLED, S.FAULT),
        (S.SWITCH_ON_DISABLED, S.NOT_READY_TO_SWITCH_ON),
        (S.FAULT_REACTION_ACTIVE, S.SWITCH_ON_DISABLED),
    ],
)
def test_unreachable_targets_are_refused(start: State, target: State) -> None:
    with pytest.raises(ValueError, match="no controlword path"):
        controlword_path(start, target)


def test_controlword_constants() -> None:
    assert (CW.SHUTDOWN, CW.SWITCH_ON, CW.ENABLE_OPERATION) == (0x06, 0x07, 0x0F)
    assert (CW.DISABLE_VOLTAGE, CW.QUICK_STOP, CW.DISABLE_OPERATION) == (0x00, 0x02, 0x07)
    assert (CW.FAULT_RESET, CW.HALT, CW.NEW_SETPOINT, CW.CHANGE_SET_IMMEDIATELY) == (
        0x80, 0x100, 0x10, 0x20)


def test_supported_modes_of_the_reference_epos4() -> None:
    assert supported_modes_bits(Mode) == 0x3A5  # 0x6502 in the reference DCF
    assert modes_from_bits(0x3A5 | 0xFFFF0000) == frozenset(Mode)
    assert supported_modes_bits([Mode.CST, Mode.CST]) == 1 << 9
