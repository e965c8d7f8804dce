"""Signal recorder: rows of named signals -> a Parquet table and a rerun recording.

Rows are buffered column by column and flushed every `flush_rows` rows, each flush one Parquet
row group and one rerun chunk per signal (send_columns), so memory stays bounded and a run cut
short keeps everything up to its last flush once `close()` runs. `on_flush` is called after
each flush (the runtime flushes the raw CAN trace with it, so both reach the disk together).
Columns are `cycle`, `time_s` (bench time: simulated seconds in lock-step) and the signals of
the first row, in SI with the unit in the name; later rows may leave signals out (NaN) but
not add new ones.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import rerun as rr

TIMELINE = "bench_time"
"""The rerun timeline of every signal: bench time as a duration (simulated s in lock-step)."""


class SignalRecorder:
    """Columnar signal recorder writing `parquet_path` and `rrd_path`."""

    def __init__(self, parquet_path: Path, rrd_path: Path, run_id: str,
                 flush_rows: int = 1000, on_flush: Callable[[], None] | None = None) -> None:
        self._parquet_path = parquet_path
        self._flush_rows = flush_rows
        self._on_flush = on_flush
        self._names: tuple[str, ...] | None = None
        self._columns: dict[str, list[float]] = {}
        self._cycles: list[int] = []
        self._parquet: pq.ParquetWriter | None = None
        self.rows = 0
        self._rerun = rr.RecordingStream("stiffbench", recording_id=run_id,
                                         send_properties=False)
        self._rerun.save(rrd_path)
        self._rerun.send_recording_name(run_id)

    def record(self, cycle: int, time_s: float, signals: dict[str, float]) -> None:
        """Buffer one row: cycle number, bench time (s) and signal values (SI)."""
        if self._names is None:
            self._names = ("time_s", *signals)
            self._columns = {name: [] for name in self._names}
        unknown = signals.keys() - self._columns.keys()
        if unknown:
            raise ValueError(f"signals {sorted(unknown)} were not in the first recorded row")
        self._cycles.append(cycle)
        self._columns["time_s"].append(time_s)
        for name in self._names[1:]:
            self._columns[name].append(signals.get(name, math.nan))
        self.rows += 1
        if len(self._cycles) >= self._flush_rows:
            self.flush()

    def flush(self) -> None:
        """Write the buffered rows as one Parquet row group and one rerun chunk per signal."""
        if not self._cycles:
            return
        arrays = {name: np.asarray(values, dtype=np.float64)
                  for name, values in self._columns.items()}
        table = pa.table({"cycle": pa.array(self._cycles, pa.int64()), **arrays})
        if self._parquet is None:
            self._parquet = pq.ParquetWriter(self._parquet_path, table.schema)
        self._parquet.write_table(table)
        times = [rr.TimeColumn(TIMELINE, duration=arrays["time_s"]),
                 rr.TimeColumn("cycle", sequence=self._cycles)]
        for name, values in arrays.items():
            if name != "time_s":
                self._rerun.send_columns(f"signals/{name}", indexes=times,
                                         columns=rr.Scalars.columns(scalars=values))
        self._cycles = []
        self._columns = {name: [] for name in self._columns}
        if self._on_flush is not None:
            self._on_flush()

    def close(self) -> None:
        """Flush and close both files (an empty table when nothing was recorded)."""
        self.flush()
        if self._parquet is None:
            pq.write_table(pa.table({"cycle": pa.array([], pa.int64()),
                                     "time_s": pa.array([], pa.float64())}),
                           self._parquet_path)
        else:
            self._parquet.close()
        self._rerun.flush()
        self._rerun.disconnect()
