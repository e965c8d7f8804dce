"""Signal recorder: rows of named signals -> an Arrow IPC stream while the run goes, a
self-describing Parquet table when it ends, and the rerun recording (bench.live_view).

Rows are buffered column by column and flushed every `flush_rows` rows or `flush_s` wall
seconds, whichever comes first; each flush appends one record batch to `signals.arrows` and
pushes it to the OS, so a run killed with SIGKILL keeps every row up to its last flush
(`read_signals` reads such a stream up to its last complete batch). `close()` turns the
stream into `signals.parquet` (one row group per batch) and removes it; `bench reindex` does
the same for a killed run. `on_flush` is called after each flush (the runtime flushes the
raw CAN trace with it, so both reach the disk together).

Columns: `cycle` (SYNC count), `time_s` (bench time: simulated seconds in lock-step) and the
signals of the first row, in SI with the unit in the name. A value's type fixes its column's:
a number (float64, NaN when a row leaves it out), a bool (flags such as the tracker's
validity) or a str (dictionary-encoded: phases, states; null when left out). Later rows may
leave signals out but not add new ones. The schema metadata holds the run id and, per column,
its unit, device and description.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from bench.live_view import RerunSink
from bench.signal_names import describe

Value = float | bool | str
RUN_ID_KEY = b"stiffbench.run_id"
FIELD_KEYS = ("unit", "device", "description")


def _arrow_type(value: Value) -> pa.DataType:
    if isinstance(value, str):
        return pa.dictionary(pa.int32(), pa.string())
    if isinstance(value, bool):
        return pa.bool_()
    return pa.float64()


def _schema(first: Mapping[str, Value], run_id: str, devices: Iterable[str]) -> pa.Schema:
    devices = tuple(devices)
    fields = [pa.field("cycle", pa.int64(), metadata={
                  "unit": "", "device": "bench", "description": "SYNC count (n-th SYNC frame "
                  "in trace.asc)"}),
              pa.field("time_s", pa.float64(), metadata={
                  "unit": "s", "device": "bench", "description": "bench time at the SYNC "
                  "(simulated s in lock-step, nominal SYNC time in real time)"})]
    for name, value in first.items():
        info = describe(name, devices)
        fields.append(pa.field(name, _arrow_type(value), metadata={
            "unit": info.unit, "device": info.device, "description": info.description}))
    return pa.schema(fields, metadata={RUN_ID_KEY: run_id.encode()})


def _missing(value: object) -> bool:
    return value is None or (isinstance(value, float) and math.isnan(value))


class SignalRecorder:
    """Columnar signal recorder writing `stream_path` (then `parquet_path`) and `rrd_path`."""

    def __init__(self, parquet_path: Path, rrd_path: Path, run_id: str, *,
                 stream_path: Path | None = None, devices: Iterable[str] = (),
                 flush_rows: int = 1000, flush_s: float = 1.0,
                 on_flush: Callable[[], None] | None = None, view: str | None = None) -> None:
        self._parquet_path = parquet_path
        self._stream_path = stream_path or parquet_path.with_suffix(".arrows")
        self._run_id = run_id
        self._devices = tuple(devices)
        self._flush_rows = flush_rows
        self._flush_s = flush_s
        self._on_flush = on_flush
        self._schema: pa.Schema | None = None
        self._columns: dict[str, list[object]] = {}
        self._numeric: list[str] = []
        self._states: list[str] = []
        self._known: frozenset[str] = frozenset()
        self._append_cycle: Callable[[object], None]  # bound by _bind_columns at the first row
        self._append_time: Callable[[object], None]
        self._numeric_appends: list[tuple[Callable[[object], None], str]] = []
        self._state_appends: list[tuple[Callable[[object], None], str]] = []
        self._file: pa.OSFile | None = None
        self._writer: pa.ipc.RecordBatchStreamWriter | None = None
        self._last_flush = time.monotonic()
        self.rows = 0
        self.rerun = RerunSink(rrd_path, run_id, self._devices, view)

    def record(self, cycle: int, time_s: float, signals: Mapping[str, Value]) -> None:
        """Buffer one row: cycle number, bench time (s) and signal values (SI)."""
        if self._schema is None:
            self._schema = _schema(signals, self._run_id, self._devices)
            self._columns = {name: [] for name in self._schema.names}
            signals_only = list(self._schema)[2:]
            self._numeric = [f.name for f in signals_only if f.type == pa.float64()]
            self._states = [f.name for f in signals_only if f.type != pa.float64()]
            self._known = frozenset(f.name for f in signals_only)
            self._bind_columns()
        if not signals.keys() <= self._known:
            unknown = sorted(set(signals) - self._known)
            raise ValueError(f"signals {unknown} were not in the first recorded row")
        self._append_cycle(cycle)
        self._append_time(time_s)
        get = signals.get
        for append, name in self._numeric_appends:
            append(get(name, math.nan))
        for append, name in self._state_appends:
            value = get(name)
            append(None if _missing(value) else value)
        self.rows += 1
        if (len(self._columns["cycle"]) >= self._flush_rows
                or time.monotonic() - self._last_flush >= self._flush_s):
            self.flush()

    def _bind_columns(self) -> None:
        """Each column's bound append, made once per batch instead of looked up per row."""
        columns = self._columns
        self._append_cycle = columns["cycle"].append
        self._append_time = columns["time_s"].append
        self._numeric_appends = [(columns[name].append, name) for name in self._numeric]
        self._state_appends = [(columns[name].append, name) for name in self._states]

    def event(self, time_s: float, cycle: int, text: str, level: str = "INFO") -> None:
        """A text event on the bench timeline (step, prompt, measurement, outcome)."""
        self.rerun.event(time_s, cycle, text, level)

    def flush(self) -> None:
        """Append the buffered rows as one record batch; send them to the recording."""
        self._last_flush = time.monotonic()
        if self._schema is None or not self._columns["cycle"]:
            return
        batch = pa.record_batch([pa.array(values, type=field.type) for field, values in
                                 zip(self._schema, self._columns.values(), strict=True)],
                                schema=self._schema)
        if self._writer is None:
            self._file = pa.OSFile(str(self._stream_path), "wb")
            self._writer = pa.ipc.new_stream(self._file, self._schema)
        self._writer.write_batch(batch)
        self._file.flush()  # type: ignore[union-attr]
        self.rerun.send(batch)
        self._columns = {name: [] for name in self._columns}
        self._bind_columns()
        if self._on_flush is not None:
            self._on_flush()

    def close(self) -> None:
        """Flush, turn the stream into signals.parquet, close the recording."""
        try:
            self.flush()
            if self._writer is not None:
                self._writer.close()
                self._file.close()  # type: ignore[union-attr]
                self._writer = None
            finish_signals(self._stream_path, self._parquet_path)
        finally:
            self.rerun.close()


def _empty_table() -> pa.Table:
    return pa.table({"cycle": pa.array([], pa.int64()), "time_s": pa.array([], pa.float64())})


def read_batches(stream_path: Path) -> tuple[pa.Schema, list[pa.RecordBatch]] | None:
    """Schema and every complete batch of an Arrow IPC stream, also of one cut off by a
    kill; None when not even the schema reached the disk."""
    batches: list[pa.RecordBatch] = []
    with pa.OSFile(str(stream_path), "rb") as file:
        try:
            reader = pa.ipc.open_stream(file)
        except (pa.ArrowInvalid, OSError):
            return None
        while True:
            try:
                batches.append(reader.read_next_batch())
            except StopIteration:
                break
            except (pa.ArrowInvalid, OSError):  # the batch being written when it died
                break
    return reader.schema, batches


def read_stream(stream_path: Path) -> pa.Table:
    """The table of every complete batch of an Arrow IPC stream (see read_batches)."""
    read = read_batches(stream_path) if stream_path.exists() else None
    return _empty_table() if read is None else pa.Table.from_batches(read[1], schema=read[0])


def finish_signals(stream_path: Path, parquet_path: Path) -> int:
    """Write signals.parquet from the stream, one row group per batch (an empty table
    without a stream), then remove the stream; returns the rows written."""
    read = read_batches(stream_path) if stream_path.exists() else None
    temporary = parquet_path.with_name(f".{parquet_path.name}.tmp")
    if read is None or not read[1]:
        table = _empty_table() if read is None else read[0].empty_table()
        pq.write_table(table, temporary)
        rows = 0
    else:
        schema, batches = read
        with pq.ParquetWriter(temporary, schema) as writer:
            for batch in batches:
                writer.write_batch(batch)
        rows = sum(len(b) for b in batches)
    temporary.replace(parquet_path)
    stream_path.unlink(missing_ok=True)
    return rows


def read_signals(folder: Path) -> pa.Table:
    """A run folder's signals: signals.parquet, or what the stream of a killed run holds."""
    parquet = folder / "signals.parquet"
    if parquet.exists():
        return pq.read_table(parquet)
    return read_stream(folder / "signals.arrows")


def column_info(table: pa.Table) -> dict[str, dict[str, str]]:
    """Unit, device and description of every column, from the table's schema metadata."""
    return {field.name: {key: (field.metadata or {}).get(key.encode(), b"").decode()
                         for key in FIELD_KEYS} for field in table.schema}


def describe_table(table: pa.Table) -> str:
    """The table's run id and column descriptions as JSON text (for people and tests)."""
    run_id = (table.schema.metadata or {}).get(RUN_ID_KEY, b"").decode()
    return json.dumps({"run_id": run_id, "columns": column_info(table)}, indent=2)
