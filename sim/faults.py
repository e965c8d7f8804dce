"""Faults the simulated bench injects at a given time, for tests of the abort paths."""

from __future__ import annotations

import enum
from dataclasses import dataclass

from protocols.emcy import GENERIC_ERROR


class FaultKind(enum.Enum):
    """What happens to the node."""

    SILENT = "silent"  # the node stops sending and hearing anything (cable cut, power loss)
    HEARTBEAT_STOP = "heartbeat_stop"  # only its heartbeat stops
    DRIVE_FAULT = "drive_fault"  # the device faults with EMCY `emcy_code`


@dataclass(frozen=True)
class FaultInjection:
    """Fault `kind` on node `node_id` from `at_s` seconds of the bench's time base on."""

    kind: FaultKind
    node_id: int
    at_s: float = 0.0
    emcy_code: int = GENERIC_ERROR

    def __post_init__(self) -> None:
        object.__setattr__(self, "kind", FaultKind(self.kind))
        if self.at_s < 0.0:
            raise ValueError(f"fault on node {self.node_id} at {self.at_s} s: time is negative")
        if not 0 <= self.emcy_code <= 0xFFFF:
            raise ValueError(f"fault on node {self.node_id}: EMCY code 0x{self.emcy_code:X} "
                             "is not 16 bits")

    @property
    def at_ns(self) -> int:
        """Start time in ns of the node time base."""
        return round(self.at_s * 1e9)
