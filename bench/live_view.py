"""The rerun recording of a run: signals.rrd, and with `--view` the same stream live in a
rerun viewer (spawned, or one already running at a gRPC URL).

Entities: `signals/DEVICE/NAME` (one scalar series per numeric signal, a text entry at each
change of a state signal such as a phase) and `events` (steps, prompts, measurements and the
outcome as text), all on the `bench_time` timeline (bench time as a duration) and `cycle`
(SYNC count). The blueprint has one tab per device with one time-series view per unit, and
the event log beside them.
"""

from __future__ import annotations

import logging
import socket
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any
from urllib.parse import urlparse

import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb

from bench.signal_names import BENCH_DEVICE

log = logging.getLogger(__name__)

TIMELINE = "bench_time"
"""The rerun timeline of every signal: bench time as a duration (simulated s in lock-step)."""
EVENTS = "events"
SPAWN = "spawn"
"""`--view` without a URL: spawn a local viewer."""
DEFAULT_VIEWER_PORT = 9876


def entity_path(device: str, name: str) -> str:
    """The entity a signal is logged to."""
    return f"signals/{device}/{name}"


def viewer_url(view: str) -> str:
    """The gRPC URL of `--view VALUE` (a full rerun URL, host:port or a port number)."""
    if view == SPAWN:
        return f"rerun+http://127.0.0.1:{DEFAULT_VIEWER_PORT}/proxy"
    if "://" in view:
        return view
    address = view if ":" in view else f"127.0.0.1:{view}"
    return f"rerun+http://{address}/proxy"


STATE = "state"
"""The group of a text (state) signal, shown as a log of its changes."""


def signal_groups(schema: pa.Schema) -> dict[str, dict[str, list[str]]]:
    """Entity paths of the signals by device, then by unit (STATE for text signals, "1" for
    numbers without a unit), from the signal table's schema metadata."""
    groups: dict[str, dict[str, list[str]]] = {}
    for field in schema:
        if field.name in ("cycle", "time_s"):
            continue
        metadata = {k.decode(): v.decode() for k, v in (field.metadata or {}).items()}
        device = metadata.get("device", BENCH_DEVICE)
        unit = metadata.get("unit", "") or (STATE if pa.types.is_dictionary(field.type)
                                            else "1")
        groups.setdefault(device, {}).setdefault(unit, []).append(
            entity_path(device, field.name))
    return groups


def reachable(url: str, timeout_s: float = 2.0) -> bool:
    """True when something accepts TCP connections at the host and port of `url`."""
    parsed = urlparse(url)
    try:
        with socket.create_connection((parsed.hostname or "127.0.0.1",
                                       parsed.port or DEFAULT_VIEWER_PORT), timeout_s):
            return True
    except OSError:
        return False


def blueprint(schema: pa.Schema) -> rrb.Blueprint:
    """One tab per device, one time-series view per unit in it; the event log beside."""
    tabs = [rrb.Vertical(*(rrb.TimeSeriesView(name=f"{device} ({unit})", origin="/",
                                              contents=paths)
                           if unit != STATE else
                           rrb.TextLogView(name=f"{device} states", origin="/",
                                           contents=paths)
                           for unit, paths in units.items()), name=device)
            for device, units in signal_groups(schema).items()]
    return rrb.Blueprint(rrb.Horizontal(rrb.Tabs(*tabs),
                                        rrb.TextLogView(name="events", origin=EVENTS),
                                        column_shares=[3, 1]),
                         collapse_panels=True)


VIEW_FLUSH_TIMEOUT_S = 5.0
"""How long the end of a run waits for a viewer that does not take the data (s)."""


class _Streams:
    """The same log calls on the file's stream and, with a viewer, on the viewer's: a viewer
    that is gone or slow never holds up or costs the file."""

    def __init__(self, streams: list[rr.RecordingStream]) -> None:
        self.streams = streams

    def __getattr__(self, name: str) -> Callable[..., None]:
        def each(*args: object, **kwargs: object) -> None:
            for stream in self.streams:
                getattr(stream, name)(*args, **kwargs)
        return each


class RerunSink:
    """Writes signals.rrd and, with `view`, streams the same data to a viewer."""

    def __init__(self, rrd_path: Path, run_id: str, devices: Iterable[str],
                 view: str | None = None) -> None:
        self.devices = tuple(devices)
        self.view_url = None if view is None else viewer_url(view)
        self._file = rr.RecordingStream("stiffbench", recording_id=run_id,
                                        send_properties=False)
        self._file.set_sinks(rr.FileSink(rrd_path))
        streams = [self._file]
        self._viewer: rr.RecordingStream | None = None
        if self.view_url is not None:
            viewer = rr.RecordingStream("stiffbench", recording_id=run_id,
                                        send_properties=False)
            if view == SPAWN:
                viewer.spawn(port=DEFAULT_VIEWER_PORT, connect=False)
            if reachable(self.view_url):
                viewer.set_sinks(rr.GrpcSink(self.view_url))
                self._viewer = viewer
                streams.append(viewer)
            else:
                log.warning("no rerun viewer answers at %s: recording to %s only",
                            self.view_url, rrd_path.name)
        self._stream: Any = _Streams(streams)
        self._stream.send_recording_name(run_id)
        self._blueprint_sent = False
        self._last_state: dict[str, str | None] = {}

    def send(self, batch: pa.RecordBatch) -> None:
        """Log one batch of rows: numeric columns as scalars, state columns' changes as text."""
        if not self._blueprint_sent:
            self._stream.send_blueprint(blueprint(batch.schema))
            self._blueprint_sent = True
        times = batch.column("time_s").to_numpy(zero_copy_only=False)
        cycles = batch.column("cycle").to_numpy(zero_copy_only=False)
        indexes = [rr.TimeColumn(TIMELINE, duration=times),
                   rr.TimeColumn("cycle", sequence=cycles)]
        for field, column in zip(batch.schema, batch.columns, strict=True):
            if field.name in ("cycle", "time_s"):
                continue
            metadata = field.metadata or {}
            device = metadata.get(b"device", BENCH_DEVICE.encode()).decode()
            path = entity_path(device, field.name)
            if pa.types.is_dictionary(field.type) or pa.types.is_string(field.type):
                self._send_changes(path, field.name, column.to_pylist(), times, cycles)
                continue
            values = column.cast(pa.float64()).to_numpy(zero_copy_only=False)
            self._stream.send_columns(path, indexes=indexes,
                                      columns=rr.Scalars.columns(scalars=values))

    def _send_changes(self, path: str, name: str, values: list[str | None],
                      times: object, cycles: object) -> None:
        last = self._last_state.get(name)
        for k, value in enumerate(values):
            if value != last and value is not None:
                self._stream.set_time(TIMELINE, duration=float(times[k]))  # type: ignore[index]
                self._stream.set_time("cycle", sequence=int(cycles[k]))  # type: ignore[index]
                self._stream.log(path, rr.TextLog(f"{name}: {value}"))
            last = value
        self._last_state[name] = last

    def event(self, time_s: float, cycle: int, text: str, level: str = "INFO") -> None:
        """A text event at bench time `time_s` (s), SYNC count `cycle`."""
        self._stream.set_time(TIMELINE, duration=time_s)
        self._stream.set_time("cycle", sequence=cycle)
        self._stream.log(EVENTS, rr.TextLog(text, level=level))

    def close(self) -> None:
        """Push everything to the file and close it; give a viewer VIEW_FLUSH_TIMEOUT_S."""
        self._file.flush()
        self._file.disconnect()
        if self._viewer is not None:
            try:
                self._viewer.flush(timeout_sec=VIEW_FLUSH_TIMEOUT_S)
            except Exception as error:  # the viewer went away: the file has everything
                log.warning("viewer at %s did not take the recording: %s", self.view_url,
                            error)
            self._viewer.disconnect()


def rebuild_recording(table: pa.Table, rrd_path: Path, run_id: str) -> None:
    """Write signals.rrd anew from a signal table (after a kill left it unreadable)."""
    devices = {(f.metadata or {}).get(b"device", b"").decode() for f in table.schema}
    sink = RerunSink(rrd_path, run_id, sorted(d for d in devices if d))
    try:
        for batch in table.to_batches(max_chunksize=10_000):
            sink.send(batch)
    finally:
        sink.close()
