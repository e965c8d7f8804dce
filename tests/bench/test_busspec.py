"""Bus spec strings -> python-can buses, and the one-line errors for bad specs."""

import can
import pytest

from bench.busspec import BusOpenError, BusSpecError, open_bus, parse_bus_spec


def test_interface_channel_and_literal_options() -> None:
    spec = parse_bus_spec("pcan:PCAN_USBBUS1,bitrate=500000,fd=true,name=lab")
    assert (spec.interface, spec.channel) == ("pcan", "PCAN_USBBUS1")
    assert spec.options == {"bitrate": 500000, "fd": True, "name": "lab"}
    assert spec.bus_kwargs(1_000_000)["bitrate"] == 500000


def test_remote_channel_keeps_its_colons() -> None:
    spec = parse_bus_spec("remote:ws://127.0.0.1:54701/")
    assert (spec.interface, spec.channel) == ("remote", "ws://127.0.0.1:54701/")
    assert spec.bus_kwargs(1_000_000) == {"interface": "remote",
                                          "channel": "ws://127.0.0.1:54701/",
                                          "bitrate": 1_000_000}


@pytest.mark.parametrize(("text", "problem"), [
    ("virtual", "expected INTERFACE:CHANNEL"),
    ("virtual:", "expected INTERFACE:CHANNEL"),
    ("warpdrive:0", "unknown python-can interface 'warpdrive'"),
    ("virtual:x,bitrate", "option 'bitrate' is not key=value"),
])
def test_bad_spec_names_itself(text: str, problem: str) -> None:
    with pytest.raises(BusSpecError) as error:
        parse_bus_spec(text)
    assert f"'{text}'" in str(error.value) and problem in str(error.value)
    assert "\n" not in str(error.value)


def test_virtual_buses_on_one_channel_hear_each_other() -> None:
    a, b = open_bus("virtual:test-busspec"), open_bus("virtual:test-busspec")
    try:
        a.send(can.Message(arbitration_id=0x80, data=b"", is_extended_id=False))
        assert b.recv(1.0).arbitration_id == 0x80
    finally:
        a.shutdown()
        b.shutdown()


def test_default_reads_python_can_configuration(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("CAN_INTERFACE", "virtual")
    monkeypatch.setenv("CAN_CHANNEL", "test-default")
    bus = open_bus("default")
    try:
        assert bus.channel_info == "Virtual bus channel test-default"
    finally:
        bus.shutdown()


def test_unreachable_bus_names_the_spec() -> None:
    with pytest.raises(BusOpenError, match=r"cannot open bus 'remote:ws://127.0.0.1:9/'"):
        open_bus("remote:ws://127.0.0.1:9/")
