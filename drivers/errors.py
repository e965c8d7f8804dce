"""Typed errors of the master side, each with a one-line message that names the problem."""

from __future__ import annotations

from protocols.errors import RunAbortedError
from protocols.sdo import abort_description


class CanopenError(RunAbortedError):
    """Base of every error the drivers raise about the bus or a device."""


class BusTimeout(CanopenError):  # noqa: N818 - the name the interface spec gives it
    """Something awaited on the bus did not happen in time."""

    def __init__(self, what: str, waited_s: float | None = None) -> None:
        self.what = what
        self.waited_s = waited_s
        after = "" if waited_s is None else f" after {waited_s:.3g} s"
        super().__init__(f"timed out{after} waiting for {what}")


class SdoAbortError(CanopenError):
    """An SDO transfer was aborted: by the device, or by the master (`reason` says why) when it
    refused a request before the bus or broke off a transfer that went wrong."""

    def __init__(self, node_id: int, index: int, sub: int, code: int,
                 reason: str | None = None) -> None:
        self.node_id = node_id
        self.index = index
        self.sub = sub
        self.code = code
        self.reason = reason
        by_master = "" if reason is None else f", aborted by the master: {reason}"
        super().__init__(f"node {node_id}: SDO abort 0x{code:08X} ({abort_description(code)}) "
                         f"at 0x{index:04X}:{sub:02X}{by_master}")

    @property
    def local(self) -> bool:
        """True when the master, not the device, aborted."""
        return self.reason is not None


class NodeMissingError(CanopenError):
    """A node neither sent a boot-up/heartbeat nor answered an SDO probe."""

    def __init__(self, node_id: int, waited_s: float) -> None:
        self.node_id = node_id
        self.waited_s = waited_s
        super().__init__(f"node {node_id} missing: no boot-up, heartbeat or SDO answer "
                         f"within {waited_s:.3g} s")


class NotReceivedError(CanopenError):
    """A driver was asked for a value the node has not sent (before its first TPDO, or an
    actual value the run does not map): drivers present only what they received."""

    def __init__(self, node_id: int, what: str) -> None:
        self.node_id = node_id
        self.what = what
        super().__init__(f"node {node_id}: {what} not received yet (no TPDO or SDO answer "
                         f"has carried it since the node started)")


class HeartbeatLostError(CanopenError):
    """A monitored node's heartbeat stopped (time base chosen by the caller, in s)."""

    def __init__(self, node_id: int, last_seen_s: float | None, timeout_s: float) -> None:
        self.node_id = node_id
        self.last_seen_s = last_seen_s
        self.timeout_s = timeout_s
        seen = "never seen" if last_seen_s is None else f"last seen at {last_seen_s:.3f} s"
        super().__init__(f"node {node_id}: heartbeat lost ({seen}, timeout {timeout_s:.3g} s)")


class DeviceFaultError(CanopenError):
    """A device reported a fault (EMCY or CiA 402 fault state); `frame` is the EMCY frame
    (COB-ID and data, as text) when one said so."""

    def __init__(self, node_id: int, error_code: int, name: str, frame: str | None = None
                 ) -> None:
        self.node_id = node_id
        self.error_code = error_code
        self.name = name
        by = "" if frame is None else f", EMCY {frame}"
        super().__init__(f"node {node_id}: device fault 0x{error_code:04X} ({name}){by}")


def frame_text(cob_id: int, data: bytes | bytearray) -> str:
    """A frame as the messages name it: `0x181 [00 12 34]`."""
    return f"0x{cob_id:03X} [{bytes(data).hex(' ')}]"


class FrameError(CanopenError):
    """A frame on one of a node's COB-IDs that its protocol does not allow: shorter than its
    PDO mapping, a second TPDO in one lock-step SYNC cycle (another sender on the COB-ID), a
    heartbeat that is none, an SDO response nobody asked for."""

    def __init__(self, node_id: int, what: str, cob_id: int, data: bytes | bytearray,
                 problem: str) -> None:
        self.node_id = node_id
        super().__init__(f"node {node_id}: {what} frame {frame_text(cob_id, data)} {problem}")


class NodeStateError(CanopenError):
    """A started node reset itself (boot-up) or left OPERATIONAL, as its boot-up or heartbeat
    frame says."""

    def __init__(self, node_id: int, what: str) -> None:
        self.node_id = node_id
        super().__init__(f"node {node_id}: {what}")


class BusError(CanopenError):
    """The bus itself failed: the interface or the python-can-remote server went away."""

    def __init__(self, bus: str, error: BaseException) -> None:
        self.bus = bus
        detail = str(error).strip().splitlines()[0] if str(error).strip() else ""
        super().__init__(f"bus {bus}: {type(error).__name__} {detail}".rstrip())


class HomingError(CanopenError):
    """A drive reported a homing error (statusword bit 13 in homing mode)."""

    def __init__(self, node_id: int, statusword: int) -> None:
        self.node_id = node_id
        self.statusword = statusword
        super().__init__(f"node {node_id}: homing error (statusword 0x{statusword:04X})")


class SafetyLimitError(CanopenError):
    """A command was refused before it reached the bus because it exceeds a safety limit.

    `limit` is a (min, max) range or a bound on the magnitude, in `unit` (SI).
    """

    def __init__(self, quantity: str, value: float, limit: float | tuple[float, float],
                 unit: str) -> None:
        self.quantity = quantity
        self.value = value
        self.limit = limit
        self.unit = unit
        bound = (f"[{limit[0]:.6g}, {limit[1]:.6g}]" if isinstance(limit, tuple)
                 else f"±{limit:.6g}")
        super().__init__(f"{quantity} {value:.6g} {unit} exceeds the safety limit {bound} {unit}; "
                         f"command refused before the bus")
