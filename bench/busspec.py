"""One bus spec string -> a python-can bus, for every backend python-can knows.

Spec forms (python-can's own terms: interface, channel, keyword options):

- `virtual:NAME`: in-process bus; every bus opened on NAME in this process hears the others.
- `socketcan:vcan0`: Linux SocketCAN. A virtual CAN device for a simulated plant in another
  process: `sudo modprobe vcan && sudo ip link add dev vcan0 type vcan && sudo ip link set up
  vcan0`. On SocketCAN the bitrate belongs to the link (`ip link set can0 type can bitrate
  1000000`), python-can ignores the one passed here.
- `remote:ws://HOST:PORT/`: the python-can-remote websocket bridge
  (`python -m can_remote -i virtual -c NAME -H 127.0.0.1 -p PORT` serves a bus to each client).
- `INTERFACE:CHANNEL[,key=value,...]`: any python-can interface, e.g.
  `pcan:PCAN_USBBUS1,bitrate=500000` or `kvaser:0`; values are TOML literals.
- `default` or `default:CONTEXT`: python-can's own configuration (environment variables
  CAN_INTERFACE/CAN_CHANNEL/CAN_BITRATE, `~/.canrc` or `~/can.conf`, section CONTEXT).

The bitrate is 1 Mbit/s unless the spec or python-can's configuration says otherwise.
"""

import logging
from dataclasses import dataclass, field
from typing import Any
from urllib.parse import urlsplit

import can

from bench.literal import parse_literal
from protocols.errors import BadInputError, RunAbortedError

DEFAULT_BITRATE = 1_000_000
log = logging.getLogger(__name__)


class BusSpecError(BadInputError):
    """A bus spec string that names no usable python-can interface and channel."""


class BusOpenError(RunAbortedError):
    """A well-formed bus spec whose bus python-can could not open."""


@dataclass(frozen=True)
class BusSpec:
    """A parsed spec: python-can interface, channel and keyword options."""

    text: str
    interface: str | None
    channel: str | None
    options: dict[str, object] = field(default_factory=dict)
    context: str | None = None

    def bus_kwargs(self, bitrate: int) -> dict[str, Any]:
        """Keyword arguments for `can.Bus`; `bitrate` (bit/s) unless the spec sets its own."""
        if self.interface is None:
            config = dict(can.util.load_config(context=self.context))
            config.setdefault("bitrate", bitrate)
            return config
        return {"interface": self.interface, "channel": self.channel, "bitrate": bitrate,
                **self.options}


def parse_bus_spec(text: str) -> BusSpec:
    """Split `INTERFACE:CHANNEL[,key=value,...]`; raises BusSpecError naming the spec."""
    head, _, context = text.partition(":")
    if head == "default":
        return BusSpec(text, None, None, context=context or None)
    interface, sep, rest = text.partition(":")
    channel, *pairs = rest.split(",")
    if not sep or not channel:
        raise BusSpecError(f"bad bus spec {text!r}: expected INTERFACE:CHANNEL, e.g. virtual:b0")
    if interface not in can.VALID_INTERFACES:
        raise BusSpecError(f"bad bus spec {text!r}: unknown python-can interface {interface!r}")
    if interface == "remote":
        _check_remote_address(text, channel)
    options: dict[str, object] = {}
    for pair in pairs:
        key, eq, value = pair.partition("=")
        if not eq or not key:
            raise BusSpecError(f"bad bus spec {text!r}: option {pair!r} is not key=value")
        try:
            options[key.strip()] = parse_literal(value.strip())
        except ValueError as error:
            raise BusSpecError(f"bad bus spec {text!r}: option {key.strip()!r}: {error}") from None
    return BusSpec(text, interface, channel, options)


def _check_remote_address(text: str, channel: str) -> None:
    """A python-can-remote channel (`HOST:PORT` or `ws://HOST:PORT/`) names a host and, if
    any, a TCP port 1-65535: a typo is bad input, not a connection refused mid-run."""
    address = urlsplit(channel if "://" in channel else f"ws://{channel}")
    try:
        port = address.port
    except ValueError:
        port = 0
    if not address.hostname or port == 0:
        raise BusSpecError(f"bad bus spec {text!r}: {channel!r} is no HOST:PORT with a TCP "
                           "port 1-65535")


def open_bus(spec: str, bitrate: int = DEFAULT_BITRATE) -> can.BusABC:
    """Open the bus `spec` names at `bitrate` (bit/s); errors name the spec."""
    parsed = parse_bus_spec(spec)
    try:
        return can.Bus(**parsed.bus_kwargs(bitrate))
    except (can.CanError, OSError, ImportError, ValueError, TypeError) as error:
        raise BusOpenError(f"cannot open bus {spec!r}: {error}") from error


def close_bus(bus: can.BusABC) -> None:
    """Shut `bus` down. A bus already gone (its interface raises: the python-can-remote
    server died, the adapter was unplugged) is logged and marked shut down, so that python-can
    does not try again when the process exits."""
    try:
        bus.shutdown()
    except Exception as error:  # each interface raises its own kinds
        log.warning("bus %s: shut down after it failed: %s", bus.channel_info, error)
        can.BusABC.shutdown(bus)
