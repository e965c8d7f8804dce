"""The raw CAN trace of a run: every frame sent and received, in Vector ASC via python-can.

ASC rather than BLF: ASC is line-oriented text, so whatever reached the disk reads back with
`can.LogReader` frame by frame, also after a hard kill, and `flush()` makes the trace complete
up to that moment. python-can's BLFWriter keeps up to 128 KiB of frames in an unwritten
container and writes the header (object count, start and stop time) only in stop(), so a run
that dies loses its last frames and its start time (measured: 848 of 50,000 frames lost; ASC,
after a flush, none). ASC costs about 2.4 us per frame, BLF 1.2 us (python-can 4.6, 2 cores).
"""

from __future__ import annotations

from pathlib import Path

import can


class TraceWriter:
    """A MasterNetwork `on_frame` tap writing every frame to an ASC file."""

    def __init__(self, path: Path) -> None:
        self._writer = can.ASCWriter(path)
        self.tx_frames = 0
        self.rx_frames = 0

    def on_frame(self, msg: can.Message, is_tx: bool) -> None:
        """Write one frame; a sent frame is marked Tx (python-can's is_rx flag).

        Every frame goes on ASC channel 1: a trace holds one bus, and python-can would
        otherwise read a channel number out of the trailing digits of a virtual channel name.
        """
        msg.channel = None
        if is_tx:
            msg.is_rx = False
            self.tx_frames += 1
        else:
            self.rx_frames += 1
        self._writer.on_message_received(msg)

    def flush(self) -> None:
        """Push every frame written so far to the disk."""
        self._writer.file.flush()

    def close(self) -> None:
        """Finish the file (ASC end marker)."""
        self._writer.stop()

    @property
    def frames(self) -> dict[str, int]:
        """Frames written, sent and received."""
        return {"tx": self.tx_frames, "rx": self.rx_frames}


SYNC_COB_ID = 0x080


def alignment(cycle_period_s: float, clock: str) -> dict[str, object]:
    """How trace.asc and signals.parquet line up (stored in results.json).

    Frames are in the trace in the order the master saw them. The n-th SYNC frame (COB-ID
    0x080) starts cycle n, and signals.parquet's `cycle` column counts the same SYNCs, so
    the TPDOs between SYNC n and SYNC n + 1 are what the row with cycle n was decoded from;
    its bench time is `time_s = cycle * cycle_period_s`. Trace timestamps are the host's
    clock at each frame (wall time; in lock-step they say nothing about bench time).
    """
    return {"sync_cob_id": SYNC_COB_ID, "cycle_period_s": cycle_period_s, "clock": clock,
            "cycle": "n-th SYNC frame in trace.asc; frames after it up to the next SYNC "
                     "belong to cycle n", "bench_time_s": "cycle * cycle_period_s"}
