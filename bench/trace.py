"""The raw CAN trace of a run: every frame sent and received, in Vector ASC via python-can.

ASC rather than BLF: ASC is line-oriented text, so whatever reached the disk reads back with
`can.LogReader` frame by frame, also after a hard kill, and `flush()` makes the trace complete
up to that moment. python-can's BLFWriter keeps up to 128 KiB of frames in an unwritten
container and writes the header (object count, start and stop time) only in stop(), so a run
that dies loses its last frames and its start time (measured: 848 of 50,000 frames lost; ASC,
after a flush, none). Frames are kept as tuples as they pass and formatted in one go at each
flush (the same lines python-can's ASCWriter writes, about 6x cheaper than its per-frame path:
each COB-ID's fixed columns are formatted once).
"""

from __future__ import annotations

from pathlib import Path

import can

from protocols.frames import DataFrame


class TraceWriter:
    """A MasterNetwork `on_frame` (and `on_data_frame`) tap writing every frame to an ASC
    file.

    The tap only keeps each frame's fields (a tuple); the ASC lines are formatted and
    written at `flush()`, which the runtime calls with every flush of the signals (every
    1000 rows or 1 s), so the hot loop pays an append, not a formatted write. What was
    flushed reads back with `can.LogReader`, also after a hard kill.
    """

    def __init__(self, path: Path) -> None:
        self._writer = can.ASCWriter(path)
        self._pending: list[tuple[float, int, int, bytes | bytearray, bool]] = []
        self._append = self._pending.append
        self._prefixes: dict[tuple[int, int, bool], str] = {}
        """An ASC line's channel, COB-ID, direction and DLC columns, per (COB-ID, DLC, Tx)."""
        self.tx_frames = 0
        self.rx_frames = 0

    def on_frame(self, msg: can.Message, is_tx: bool) -> None:
        """Keep one frame for the next flush; a sent frame is marked Tx."""
        if is_tx:
            self.tx_frames += 1
        else:
            self.rx_frames += 1
        if msg.is_error_frame or msg.is_remote_frame or msg.is_extended_id or msg.is_fd:
            self.flush()  # rare frames: python-can's writer, in order with the rest
            self._write_with_python_can(msg, is_tx)
            return
        self._append((msg.timestamp, msg.arbitration_id, msg.dlc, msg.data, is_tx))

    def on_data_frame(self, frame: DataFrame, is_tx: bool) -> None:
        """`on_frame` of a standard data frame passed as a tuple (protocols.frames)."""
        if is_tx:
            self.tx_frames += 1
        else:
            self.rx_frames += 1
        timestamp, cob_id, data = frame
        self._append((timestamp, cob_id, len(data), data, is_tx))

    def _write_with_python_can(self, msg: can.Message, is_tx: bool) -> None:
        """Every frame goes on ASC channel 1: a trace holds one bus, and python-can would
        otherwise read a channel number out of the trailing digits of a channel name."""
        msg.channel = None
        msg.is_rx = not is_tx
        self._writer.on_message_received(msg)

    def flush(self) -> None:
        """Write every frame kept so far and push the file to the disk."""
        pending, writer = self._pending, self._writer
        if pending and not writer.header_written:  # the header, from the first frame
            timestamp, cob_id, dlc, data, is_tx = pending.pop(0)
            first = can.Message(timestamp=timestamp, arbitration_id=cob_id,
                                is_extended_id=False, dlc=dlc, data=bytes(data), check=False)
            self._write_with_python_can(first, is_tx)
        started, prefixes = writer.started, self._prefixes
        lines: list[str] = []
        line = lines.append
        for timestamp, cob_id, dlc, data, is_tx in pending:
            prefix = prefixes.get((cob_id, dlc, is_tx))
            if prefix is None:  # each COB-ID's fixed part formatted once
                prefix = prefixes[cob_id, dlc, is_tx] = (
                    f" 1  {cob_id:<15X} {'Tx' if is_tx else 'Rx'}   d {dlc:x} ")
            line(f"{timestamp - started if timestamp >= started else timestamp: 9.6f}"
                 f"{prefix}{data.hex(' ').upper()}\n")
        writer.file.write("".join(lines))
        pending.clear()
        writer.file.flush()

    def close(self) -> None:
        """Write what is kept and finish the file (ASC end marker)."""
        self.flush()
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
