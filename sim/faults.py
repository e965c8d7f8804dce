"""Faults the simulated bench injects at a given time, for tests of the abort paths and the
fault campaign (docs/fault-campaign.md).

Node faults act on one node (`node_id`): it goes silent, stops its heartbeat, faults (with or
without EMCY), resets itself, stops answering SDO, or its outgoing frames are lost, cut short,
destroyed (an error frame instead) or its TPDOs leave one SYNC late, each frame with
probability `rate` from a stream seeded by `seed`; or another sender puts garbage on one of
its COB-IDs. Bench faults act on the whole bench: a signal to the process the simulation runs
in (an in-process run: the master's), a fault of the plant (a spring or a cable breaking).
"""

from __future__ import annotations

import enum
import random
import signal
from collections.abc import Callable
from dataclasses import dataclass

from protocols.emcy import GENERIC_ERROR


class FaultKind(enum.Enum):
    """What happens, to the node or to the bench."""

    SILENT = "silent"  # the node stops sending and hearing anything (cable cut, power loss)
    HEARTBEAT_STOP = "heartbeat_stop"  # only its heartbeat stops
    DRIVE_FAULT = "drive_fault"  # the device faults with EMCY `emcy_code` (0: no EMCY)
    FRAME_LOSS = "frame_loss"  # each frame it sends is lost with probability `rate`
    CORRUPT_FRAMES = "corrupt_frames"  # ... arrives one byte short
    ERROR_FRAMES = "error_frames"  # ... is destroyed on the wire: an error frame instead
    TPDO_LATE = "tpdo_late"  # its TPDOs leave one SYNC late
    RESET = "reset"  # it resets itself (a power glitch): boot-up, then its power-on state
    SDO_MUTE = "sdo_mute"  # it stops answering SDO; PDOs and heartbeat go on
    GARBAGE = "garbage"  # another sender puts `count` random frames on its TPDO1 (`cob_id`)
    SIGNAL = "signal"  # the simulation's process gets `signal`, `count` times
    PLANT = "plant"  # the plant's own fault `plant_fault` ("break_spring:1", ...)


BENCH_FAULTS = frozenset({FaultKind.SIGNAL, FaultKind.PLANT})
"""Faults of the whole bench: they name no node."""
LINK_FAULTS = frozenset({FaultKind.FRAME_LOSS, FaultKind.CORRUPT_FRAMES,
                         FaultKind.ERROR_FRAMES, FaultKind.TPDO_LATE})
"""Faults of a node's outgoing frames (FaultyLink)."""
SIGNALS = ("SIGINT", "SIGTERM")


@dataclass(frozen=True)
class FaultInjection:
    """Fault `kind` on node `node_id` (None for a bench fault) from `at_s` seconds of the
    bench's time base on; the other fields parameterise the kinds that use them."""

    kind: FaultKind
    node_id: int | None = None
    at_s: float = 0.0
    emcy_code: int = GENERIC_ERROR
    rate: float = 1.0
    """Probability that a frame is hit (the link faults)."""
    seed: int = 0
    """Seed of the random stream of the link faults and of the garbage."""
    signal: str = "SIGINT"
    count: int = 1
    """Signals (the first at `at_s`, each further one with the next frame the simulation
    handles), or garbage frames."""
    cob_id: int | None = None
    """COB-ID of the garbage (default: the node's TPDO1)."""
    plant_fault: str = ""

    def __post_init__(self) -> None:
        kind = FaultKind(self.kind)
        object.__setattr__(self, "kind", kind)
        where = "the bench" if self.node_id is None else f"node {self.node_id}"
        if self.node_id is None and kind not in BENCH_FAULTS:
            raise ValueError(f"fault {kind.value} needs a node_id (it is a node fault)")
        if self.node_id is not None and kind in BENCH_FAULTS:
            raise ValueError(f"fault {kind.value} names no node_id (it is a bench fault)")
        if self.at_s < 0.0:
            raise ValueError(f"fault on {where} at {self.at_s} s: time is negative")
        if not 0 <= self.emcy_code <= 0xFFFF:
            raise ValueError(f"fault on {where}: EMCY code 0x{self.emcy_code:X} "
                             "is not 16 bits")
        if not 0.0 < self.rate <= 1.0:
            raise ValueError(f"fault on {where}: rate {self.rate} must be in (0, 1]")
        if self.signal not in SIGNALS:
            raise ValueError(f"fault on {where}: signal {self.signal!r} (one of "
                             f"{', '.join(SIGNALS)})")
        if self.count < 1:
            raise ValueError(f"fault on {where}: count {self.count} must be >= 1")

    @property
    def at_ns(self) -> int:
        """Start time in ns of the node time base."""
        return round(self.at_s * 1e9)

    @property
    def signum(self) -> int:
        """The signal number of `signal`."""
        return int(getattr(signal, self.signal))


Send = Callable[[int, bytes], None]


def is_tpdo(cob_id: int, node_id: int) -> bool:
    """True for the COB-ID of one of the node's four TPDOs (predefined connection set)."""
    return cob_id - node_id in (0x180, 0x280, 0x380, 0x480)


class FaultyLink:
    """A node's outgoing frames through a link fault (LINK_FAULTS) from the moment it is
    injected: `send` passes a frame on, `send_error` puts an error frame on the bus; late
    TPDOs wait in `held` until `release` (the next SYNC)."""

    def __init__(self, fault: FaultInjection, send: Send, send_error: Callable[[], None]
                 ) -> None:
        assert fault.node_id is not None
        self.fault = fault
        self.node_id = fault.node_id
        self._send = send
        self._send_error = send_error
        self._random = random.Random(fault.seed).random
        self.held: list[tuple[int, bytes]] = []

    def __call__(self, cob_id: int, data: bytes) -> None:
        """The node sends a frame."""
        kind = self.fault.kind
        if kind is FaultKind.TPDO_LATE:
            if is_tpdo(cob_id, self.node_id):
                self.held.append((cob_id, data))
            else:
                self._send(cob_id, data)
            return
        if self._random() >= self.fault.rate:
            self._send(cob_id, data)
        elif kind is FaultKind.CORRUPT_FRAMES:
            self._send(cob_id, data[:-1])
        elif kind is FaultKind.ERROR_FRAMES:
            self._send_error()

    def release(self) -> None:
        """Send the TPDOs held back from the last cycle."""
        held, self.held = self.held, []
        for cob_id, data in held:
            self._send(cob_id, data)


def garbage_frames(fault: FaultInjection) -> list[tuple[int, bytes]]:
    """The `count` frames of random length (0..8) and data a GARBAGE fault sends."""
    assert fault.node_id is not None
    rng = random.Random(fault.seed)
    cob_id = 0x180 + fault.node_id if fault.cob_id is None else fault.cob_id
    return [(cob_id, rng.randbytes(rng.randrange(9))) for _ in range(fault.count)]
