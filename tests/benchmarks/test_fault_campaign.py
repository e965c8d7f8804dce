"""The fault campaign's table (docs/fault-campaign.md): every row meets the campaign's
criteria, every kind is there on both benches, and rows run again give the same results."""

from __future__ import annotations

from pathlib import Path

import pytest

from benchmarks.fault_campaign import DOC, KINDS, OUT_OF_PROCESS, Row, run_row, table
from protocols.cia402 import State

SAFE = {State.SWITCH_ON_DISABLED.name, State.FAULT.name, State.FAULT_REACTION_ACTIVE.name,
        State.QUICK_STOP_ACTIVE.name}
"""Disabled, or in the drive's own fault reaction (which ends disabled)."""


def table_rows() -> list[dict[str, str]]:
    """The in-process rows of the committed table, by column name."""
    lines = DOC.read_text(encoding="utf-8").splitlines()
    header = next(i for i, line in enumerate(lines) if line.startswith("| fault | bench |"))
    names = [cell.strip() for cell in lines[header].strip("|").split("|")]
    rows = []
    for line in lines[header + 2:]:
        if not line.startswith("|"):
            break
        cells = [cell.strip() for cell in line.strip("|").split(" | ")]
        rows.append(dict(zip(names, cells, strict=True)))
    return rows


def as_table_row(row: Row) -> dict[str, str]:
    """What `row` shows in the table, for comparison with the committed one."""
    return {"fault": row.kind, "bench": row.bench, "outcome": row.outcome,
            "exit": str(row.exit_code), "reason": row.reason.replace("|", "\\|"),
            "reaction (cycles)": "-" if row.reaction_cycles is None else str(row.reaction_cycles),
            "bound": str(row.bound_cycles),
            "final states": ", ".join(f"{n}: {s}" for n, s in row.final_states.items()),
            "samples before fault": "yes" if row.samples_before_fault else "NO",
            "ok": "yes" if row.ok else "NO"}


def test_every_kind_is_in_the_table_on_both_benches() -> None:
    empty, text = table([]), DOC.read_text(encoding="utf-8")  # written by the generator:
    assert text.startswith(empty.split("| fault | bench | outcome | exit")[0])
    assert text.endswith(empty.split("Faults that need processes")[1])
    rows = table_rows()
    assert [(r["fault"], r["bench"]) for r in rows] == [
        (kind.name, bench) for kind in KINDS for bench in kind.benches]
    kinds = {r["fault"] for r in rows} | {kind for kind, *_ in OUT_OF_PROCESS}
    assert len(kinds) >= 16


@pytest.mark.parametrize("row", table_rows(), ids=lambda r: f"{r['fault']}-{r['bench']}")
def test_every_row_aborts_naming_the_fault_with_every_drive_stopped_in_time(
        row: dict[str, str]) -> None:
    assert (row["outcome"], row["exit"], row["ok"]) == ("ABORTED", "3", "yes")
    assert 0 <= int(row["reaction (cycles)"]) <= int(row["bound"])
    states = [part.split(": ")[1] for part in row["final states"].split(", ")]
    assert len(states) in (2, 6) and set(states) <= SAFE
    assert row["samples before fault"] == "yes"


@pytest.mark.parametrize(("kind", "bench"), [
    ("drive fault without EMCY", "vsa-hd"),
    ("Ctrl-C twice", "cable-robot"),
    ("spring break / cable break", "vsa-hd"),
    ("garbage on the master's COB-IDs", "cable-robot"),
])
def test_a_row_run_again_is_the_row_of_the_table(kind: str, bench: str,
                                                  tmp_path: Path) -> None:
    fault = next(k for k in KINDS if k.name == kind)
    committed = next(r for r in table_rows() if (r["fault"], r["bench"]) == (kind, bench))
    assert as_table_row(run_row(fault, bench, tmp_path)) == committed
