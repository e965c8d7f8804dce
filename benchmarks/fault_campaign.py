"""Fault campaign: each injectable fault on a short drive-check of a simulated bench, with the
master's measured reaction, the outcome and every drive's final state -> docs/fault-campaign.md.

Every in-process row is a real `bench run drive-check` (lock-step, deterministic) on the
VSA-HD bench (two EPOS4, nodes 1-2, encoder 3, clamp sensor 4) or the cable robot (six slider
EPOS4, nodes 1-6, force sensor 10) with one fault of sim.faults injected at FAULT_AT_S. From
the run folder:

- reaction: SYNC cycles from the fault to the master's first stop command (a controlword write
  by SDO or an NMT command), for the runs that abort;
- bound: the node's heartbeat timeout + 2 cycles, the longest a fault may stay unnoticed;
- final: every simulated drive's own CiA 402 state once the master has been gone for its
  heartbeat consumer's timeout (0x1016) + 2 cycles: what the drive did by itself, since a
  drive stopped by NMT or cut off answers nothing on the bus;
- samples: signals.parquet readable with every cycle recorded before the fault.

Rows whose fault kills a process (the master by SIGKILL, the python-can-remote server) or
fills the disk need processes of their own; they are listed with the test that checks them.

    PYTHONPATH=. python benchmarks/fault_campaign.py [--out docs/fault-campaign.md]
"""

from __future__ import annotations

import argparse
import io
import math
import tempfile
import tomllib
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import can
import pyarrow.parquet as pq

import bench.session as session
from bench.run_record import EXIT_CODES
from bench.session import InProcessSimulation, RunRequest, run_procedure
from protocols.cia402 import State
from sim.cia402.drive import VirtualCia402Drive
from sim.simbench import SimBench

FAULT_AT_S = 0.1
"""When every fault starts (s of bench time): in drive-check's CSP move."""
SHORT_CHECK = ("procedure.settle_s=0.6",)
"""drive-check held long enough after its move for a heartbeat timeout (0.35 s) to come."""
DOC = Path(__file__).resolve().parent.parent / "docs" / "fault-campaign.md"
DRIVES = {"vsa-hd": (1, 2), "cable-robot": (1, 2, 3, 4, 5, 6)}
"""Drive node-IDs of each bench."""
SENSOR = {"vsa-hd": 3, "cable-robot": 10}
"""A sensor node of each bench (its EMCY must abort as a drive's does)."""
PLANT_FAULT = {"vsa-hd": "break_spring:1", "cable-robot": "break_cable:1"}
SAFE = {State.SWITCH_ON_DISABLED, State.FAULT, State.FAULT_REACTION_ACTIVE,
        State.QUICK_STOP_ACTIVE}
"""Final states that are safe: disabled, or in the drive's fault reaction (quick stop ramp or
fault reaction, ending disabled as 0x605A and 0x6007 say)."""


@dataclass(frozen=True)
class Kind:
    """One kind of fault: its sim.faults table (`{node}` and `{sensor}` filled in per bench)
    and what the reason must say."""

    name: str
    fault: str
    reason: str
    benches: tuple[str, ...] = ("vsa-hd", "cable-robot")
    on_sdo: bool = False
    """The master can notice it only when it next uses SDO with the node: the reaction counts
    from that request, its bound is the SDO timeout + 2 cycles."""


KINDS = (
    Kind("node silent", "kind='silent', node_id={node}", "node {node}"),
    Kind("heartbeat stop", "kind='heartbeat_stop', node_id={node}", "node {node}: heartbeat"),
    Kind("drive fault with EMCY", "kind='drive_fault', node_id={node}, emcy_code=0x3210",
         "node {node}: device fault 0x3210"),
    Kind("drive fault without EMCY", "kind='drive_fault', node_id={node}, emcy_code=0",
         "node {node}: device fault"),
    Kind("following error", "kind='drive_fault', node_id={node}, emcy_code=0x8611",
         "node {node}: device fault 0x8611"),
    Kind("sensor EMCY", "kind='drive_fault', node_id={sensor}, emcy_code=0x7320",
         "node {sensor}: device fault 0x7320"),
    Kind("frame loss 5 %", "kind='frame_loss', node_id={node}, rate=0.05, seed=1",
         "node {node}"),
    Kind("corrupted frames", "kind='corrupt_frames', node_id={node}, rate=0.05, seed=1",
         "node {node}: "),
    Kind("error frames", "kind='error_frames', node_id={node}, rate=0.05, seed=1",
         "node {node}"),
    Kind("node reset (boot-up)", "kind='reset', node_id={node}", "node {node}"),
    Kind("SDO timeout", "kind='sdo_mute', node_id={node}", "node {node}", on_sdo=True),
    Kind("late TPDO", "kind='tpdo_late', node_id={node}", "node {node}"),
    Kind("garbage on the master's COB-IDs", "kind='garbage', node_id={node}, count=3, seed=3",
         "node {node}: TPDO"),
    Kind("Ctrl-C once", "kind='signal', signal='SIGINT'", "interrupted (Ctrl-C)"),
    Kind("Ctrl-C twice", "kind='signal', signal='SIGINT', count=2", "interrupted (Ctrl-C)"),
    Kind("SIGTERM", "kind='signal', signal='SIGTERM'", "interrupted (SIGTERM"),
    Kind("spring break / cable break", "kind='plant', plant_fault='{plant}'",
         "node {node}: device fault"),
)

OUT_OF_PROCESS = (
    ("master killed (SIGKILL)", "single-drive over python-can-remote",
     "drives stop by their own heartbeat consumer (0x8130, quick stop, SWITCH ON DISABLED); "
     "records: RUNNING results.json", "tests/bench/test_remote.py, "
     "tests/bench/test_crash_safety.py"),
    ("python-can-remote server killed", "single-drive over python-can-remote",
     "ABORTED naming the bus, exit 3, results.json written", "tests/bench/test_remote.py"),
    ("sim process killed (SIGKILL)", "single-drive over python-can-remote",
     "ABORTED naming node 1 (its TPDOs stop), exit 3, results.json written",
     "tests/bench/test_remote.py"),
    ("disk full", "single-drive", "ABORTED naming the disk, exit 3 (records engineer)",
     "tests/bench/test_crash_safety.py"),
)
"""(kind, bench, outcome, checked by) of the faults that need processes of their own."""


@dataclass(frozen=True)
class Row:
    """One fault on one bench, as measured."""

    kind: str
    bench: str
    outcome: str
    exit_code: int
    reason: str
    reason_expected: str
    reaction_cycles: int | None
    bound_cycles: int
    final_states: dict[int, str]
    samples_before_fault: bool

    @property
    def ok(self) -> bool:
        """The campaign's criteria: aborted with the expected reason within the bound, every
        drive disabled (or in its fault reaction), the samples before the fault readable."""
        return (self.outcome == "ABORTED" and self.exit_code == 3
                and self.reason_expected in self.reason
                and self.reaction_cycles is not None
                and 0 <= self.reaction_cycles <= self.bound_cycles
                and all(State[s] in SAFE for s in self.final_states.values())
                and self.samples_before_fault)


def _fault_sets(kind: Kind, bench: str) -> tuple[str, str]:
    """(the `--set` of the fault, the reason it must give) of `kind` on `bench`."""
    fill = {"node": DRIVES[bench][0], "sensor": SENSOR[bench], "plant": PLANT_FAULT[bench]}
    fault = "{" + kind.fault.format(**fill) + f", at_s={FAULT_AT_S}" + "}"
    return f"sim.faults=[{fault}]", kind.reason.format(**fill)


def _reaction(folder: Path, start_sync: int, sdo_node: int | None) -> int | None:
    """SYNCs from `start_sync` (or from the first SDO request to `sdo_node` after it) to the
    master's first stop command (an NMT command or a controlword write by SDO) in the run's
    trace.asc; None without one."""
    syncs, start = 0, None if sdo_node is not None else start_sync
    for frame in can.LogReader(str(folder / "trace.asc")):
        cob_id, data = frame.arbitration_id, bytes(frame.data)
        if frame.is_error_frame or frame.is_rx:
            continue
        if cob_id == 0x080:
            syncs += 1
        elif start is None:
            if syncs >= start_sync and sdo_node is not None and cob_id == 0x600 + sdo_node:
                start = syncs
        elif syncs >= start and (
                cob_id == 0x000 or (cob_id & 0x780 == 0x600 and data[:4] == b"\x2b\x40\x60\x00")):
            return syncs - start
    return None


@contextmanager
def _simulations() -> Iterator[list[InProcessSimulation]]:
    """The in-process simulations the runs in the block build, to look at their devices."""
    built: list[InProcessSimulation] = []
    simulate = session.simulate

    def kept(*args: Any, **kwargs: Any) -> InProcessSimulation:
        built.append(simulate(*args, **kwargs))
        return built[-1]
    session.simulate = kept
    try:
        yield built
    finally:
        session.simulate = simulate


def _drive_state(simulated: SimBench, node_id: int) -> State:
    """The CiA 402 state simulated drive `node_id` is in."""
    drive = simulated.device(node_id)
    assert isinstance(drive, VirtualCia402Drive)
    return drive.state


def run_row(kind: Kind, bench: str, out: Path) -> Row:
    """Run drive-check on `bench` with fault `kind`; the row as measured."""
    fault, reason = _fault_sets(kind, bench)
    with _simulations() as built:
        record, folder = run_procedure(
            RunRequest("drive-check", sets=(f"bench.name='{bench}'", *SHORT_CHECK, fault),
                       out_dir=out, render_reports=False),
            stdin=io.StringIO(), stderr=io.StringIO())
    config = tomllib.loads((folder.path / "config.toml").read_text())
    period_s = float(config["bench"]["cycle_period_s"])
    fault_sync = round(FAULT_AT_S / period_s)
    first = DRIVES[bench][0]
    reaction = (_reaction(folder.path, fault_sync, first if kind.on_sdo else None)
                if str(record.outcome) == "ABORTED" else None)
    simulated = built[0].simulation.bench
    assert isinstance(simulated, SimBench)
    simulated.run_without_master(
        math.ceil(float(config["bench"]["master_heartbeat_timeout_s"]) / period_s) + 2)
    states = {n: _drive_state(simulated, n).name for n in DRIVES[bench]}
    timeout = "sdo_timeout_s" if kind.on_sdo else "heartbeat_timeout_s"
    timeout_s = max(float(node.get(timeout, 0.0)) for node in config["nodes"].values())
    bound = math.ceil(timeout_s / period_s) + 2
    signals = pq.read_table(folder.path / "signals.parquet", columns=["cycle"])
    cycles = set(signals.column("cycle").to_pylist())
    samples = all(c in cycles for c in range(1, fault_sync))
    return Row(kind.name, bench, str(record.outcome), EXIT_CODES[record.outcome],
               record.reason or "", reason, reaction, bound, states, samples)


def run_campaign(kinds: tuple[Kind, ...] = KINDS, out: Path | None = None) -> list[Row]:
    """Every kind on every bench it applies to (run folders in `out`, else a temporary one)."""
    with tempfile.TemporaryDirectory(prefix="fault-campaign-") as scratch:
        folder = out or Path(scratch)
        return [run_row(kind, bench, folder) for kind in kinds for bench in kind.benches]


def table(rows: list[Row]) -> str:
    """The campaign as a Markdown document."""
    lines = [
        "# Fault campaign",
        "",
        "Generated by `PYTHONPATH=. python benchmarks/fault_campaign.py`; asserted by",
        "tests/benchmarks/test_fault_campaign.py. Each row: `bench run drive-check` on the",
        "simulated bench (lock-step; VSA-HD 1 ms, cable robot 5 ms cycle) with one fault",
        f"from {FAULT_AT_S} s on. A TPDO that does not come is waited for 1 s (wall time).",
        "Reaction: SYNC cycles from the fault to the master's first stop command; bound:",
        "heartbeat timeout + 2 cycles. An SDO timeout can be noticed only when the master",
        "next uses SDO with the node: its reaction counts from that request (lock-step, the",
        "wait itself passes no SYNC), its bound is the SDO timeout + 2 cycles. A broken spring",
        "or cable faults the drives (EMCY 0x1000), which is what the bus can tell the master.",
        "Final: each simulated drive's own CiA 402 state (node: state) once the master has",
        "been gone for its heartbeat consumer's timeout + 2 cycles; safe: disabled, or in its",
        "fault reaction. Samples: every cycle recorded before the fault is readable in",
        "signals.parquet.",
        "Exit codes as documented: 0 PASS, 1 FAIL, 2 bad input, 3 aborted.",
        "",
        "| fault | bench | outcome | exit | reason | reaction (cycles) | bound | final states"
        " | samples before fault | ok |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        states = ", ".join(f"{n}: {s}" for n, s in r.final_states.items())
        reason = r.reason.replace("|", "\\|")
        lines.append(f"| {r.kind} | {r.bench} | {r.outcome} | {r.exit_code} | {reason} | "
                     f"{'-' if r.reaction_cycles is None else r.reaction_cycles} | "
                     f"{r.bound_cycles} | {states} | {'yes' if r.samples_before_fault else 'NO'}"
                     f" | {'yes' if r.ok else 'NO'} |")
    lines += ["", "Faults that need processes of their own (checked by the tests named):", "",
              "| fault | bench | outcome | checked by |", "|---|---|---|---|"]
    lines += [f"| {kind} | {bench} | {outcome} | {tests} |"
              for kind, bench, outcome, tests in OUT_OF_PROCESS]
    return "\n".join(lines) + "\n"


def main() -> None:
    """Run the campaign and write its table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DOC, help="the Markdown file to write")
    args = parser.parse_args()
    rows = run_campaign()
    args.out.write_text(table(rows), encoding="utf-8")
    failed = [f"{r.kind} on {r.bench}" for r in rows if not r.ok]
    print(f"{len(rows)} rows, {len(rows) - len(failed)} ok; written to {args.out}")
    for name in failed:
        print(f"  not ok: {name}")


if __name__ == "__main__":
    main()
