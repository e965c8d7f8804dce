"""Fixtures shared by the tests: fresh virtual CAN channels and bus pairs; and, for the VSA-HD
bench and procedure tests, in-process runs and what the bus saw.

`run_vsa` runs a procedure of the vsa-hd bench in-process (bench.session.run_procedure) with
`--set` overrides, once per session for the same arguments (tests that look at one run from
different sides share it); `default_datasheet` is the default `vsa-datasheet` run;
`drive_states_on_bus` reads each drive's last statusword from a run's CAN trace, as a tester
with a bus monitor would, so the abort tests need no handle on the simulation;
`pass_only_on_truth` is the check of issue 11's acceptance 2 that a run on a plant that differs
from its description PASSes only with its figures on the plant's truth.
"""

from __future__ import annotations

import io
import itertools
import json
import os
from collections.abc import Callable, Collection, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

import can
import pytest

from bench.run_record import EXIT_CODES
from bench.session import RunRequest, run_procedure
from protocols.cia402 import State, state_from_statusword
from protocols.sdo import SdoKind, decode_sdo

STATUSWORD = 0x6041
os.environ["STIFFBENCH_CONFIG"] = str(Path(__file__).with_name("no-user-config.toml"))
"""The tests never read the user's own config (its [archive] would send runs elsewhere)."""
REFERENCE_DCF = (Path(__file__).resolve().parents[1].parent / "shared" / "reference" / "epos4"
                 / "epos4_50_15_node1.dcf")
"""maxon's DCF of a real EPOS4 50/15, in the `shared/` folder beside the repository."""
SHARED_FIXTURES = ("default_datasheet", "runs", "calibration_file", "postgres_url")
"""Expensive session or module fixtures: with parallel workers (pytest-xdist, --dist
loadgroup), the tests that use one run on the same worker, so it is made once."""


RUN_FIXTURES = ("run_vsa", "run_cable", "default_datasheet", "calibration_file", "runs")
"""Fixtures that run whole procedures: a test that uses one is end to end (`e2e`)."""
E2E_FILES = ("test_docs_examples.py", "bench/test_remote.py", "bench/test_crash_safety.py",
             "bench/test_session.py", "bench/test_archive.py", "bench/sweep/test_sweep.py",
             "bench/benches/test_cable_robot.py", "bench/benches/test_vsa_hd.py",
             "benchmarks/test_fault_campaign.py")
"""Test files (under tests/) whose tests run procedures or `bench` processes themselves."""


@pytest.hookimpl(tryfirst=True)  # before `-m` selects on the markers
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Mark the end-to-end tests `e2e` (RUN_FIXTURES, E2E_FILES); group the tests of each
    shared expensive fixture on one worker (SHARED_FIXTURES)."""
    tests = Path(__file__).parent
    for item in items:
        used = getattr(item, "fixturenames", ())
        shared = [name for name in SHARED_FIXTURES if name in used]
        if shared:
            item.add_marker(pytest.mark.xdist_group(shared[0]))
        if (any(name in used for name in RUN_FIXTURES)
                or item.path.relative_to(tests).as_posix() in E2E_FILES):
            item.add_marker(pytest.mark.e2e)


SHORT_DATASHEET = (
    "procedure.torque_deformation.preset_fractions=[0.0, 0.9, 1.0]",
    "procedure.torque_deformation.approaches=1", "procedure.settling.hold_s=0.2",
    "procedure.limits.hold_s=0.15", "procedure.limits.ramp_s=1.0")
"""A shorter vsa-datasheet: three presets visited once, shorter holds and ramps (35 s
simulated instead of 65 s)."""


@dataclass(frozen=True)
class VsaRun:
    """One in-process run: exit code, results.json and the run folder."""

    code: int
    results: dict
    folder: Path

    def measured(self, name: str) -> float:
        """The value of measurement `name`."""
        return self.results["measurements"][name]["value"]

    def truth(self, name: str) -> float:
        """The simulated plant's true value of `name`."""
        return self.results["sim_truth"][name]


def _run(out: Path, procedure: str, sets: tuple[str, ...]) -> VsaRun:
    record, folder = run_procedure(RunRequest(procedure=procedure, sets=sets, out_dir=out),
                                   stdin=io.StringIO(), stderr=io.StringIO())
    results = json.loads((folder.path / "results.json").read_text())
    return VsaRun(EXIT_CODES[record.outcome], results, folder.path)


@pytest.fixture(scope="session")
def run_vsa(tmp_path_factory: pytest.TempPathFactory) -> Callable[..., VsaRun]:
    """Run a vsa-hd procedure in-process with `--set` overrides (cached per arguments)."""
    out = tmp_path_factory.mktemp("vsa-runs")
    runs: dict[tuple[str, ...], VsaRun] = {}

    def run(procedure: str, *sets: str) -> VsaRun:
        key = (procedure, *sets)
        if key not in runs:
            runs[key] = _run(out, procedure, sets)
        return runs[key]

    return run


@pytest.fixture(scope="session")
def default_datasheet(run_vsa: Callable[..., VsaRun]) -> VsaRun:
    """The default `bench run vsa-datasheet`."""
    return run_vsa("vsa-datasheet")


@pytest.fixture(scope="session")
def short_datasheet() -> tuple[str, ...]:
    """`--set`s of a shorter vsa-datasheet."""
    return SHORT_DATASHEET


def _statuswords(trace: Path, node_ids: tuple[int, ...]) -> dict[int, int]:
    """Last statusword of each node on the bus: its TPDO1 or an SDO upload of 0x6041."""
    last: dict[int, int] = {}
    for msg in can.LogReader(str(trace)):
        node = msg.arbitration_id & 0x7F
        if node not in node_ids or msg.is_error_frame:
            continue
        function = msg.arbitration_id - node
        if function == 0x180 and msg.dlc >= 2:
            last[node] = int.from_bytes(msg.data[:2], "little")
        elif function == 0x580 and msg.dlc == 8:
            frame = decode_sdo(bytes(msg.data), is_request=False)
            if frame.kind is SdoKind.UPLOAD_RESPONSE_EXPEDITED and frame.index == STATUSWORD:
                last[node] = int.from_bytes(frame.payload[:2], "little")
    return last


@pytest.fixture
def drive_states_on_bus() -> Callable[[Path], dict[int, State]]:
    """CiA 402 state of drives 1 and 2 from the last statusword in a run's trace.asc."""
    def states(folder: Path) -> dict[int, State]:
        return {node: state_from_statusword(word)
                for node, word in _statuswords(folder / "trace.asc", (1, 2)).items()}
    return states


TRUTH_TOLERANCE = 0.05
"""Issue 11, acceptance 2: a run that PASSes has every figure within 5 % of the plant's truth."""


def _pass_only_on_truth(results: dict, measured: Mapping[str, float],
                        truth: Mapping[str, float], figures: Collection[str],
                        tolerances: Mapping[str, float] | None = None, *,
                        whatever_the_outcome: bool = False) -> None:
    """A PASS only with every one of `figures` measured and within its tolerance
    (`tolerances`, relative, else TRUTH_TOLERANCE) of the plant's `truth`; any other outcome
    says why, and, `whatever_the_outcome`, has what it measured within the tolerances too."""
    if results["outcome"] == "PASS":
        assert set(measured) == set(figures), (sorted(measured), sorted(figures))
    else:
        assert results["reason"], results["outcome"]
        if not whatever_the_outcome:
            return
    allowed = tolerances or {}
    off = {name: value / truth[name] - 1.0 for name, value in measured.items()
           if not abs(value / truth[name] - 1.0) <= allowed.get(name, TRUTH_TOLERANCE)}
    assert not off, off


@pytest.fixture
def pass_only_on_truth() -> Callable[..., None]:
    """The check of a run on a plant that differs from its description (issue 11,
    acceptance 2): `check(results, measured, truth, figures, tolerances=None, *,
    whatever_the_outcome=False)`."""
    return _pass_only_on_truth


_channels = itertools.count()


@pytest.fixture
def channel() -> str:
    """A python-can virtual channel name no other test uses."""
    return f"stiffbench-test-{os.getpid()}-{next(_channels)}"


@pytest.fixture
def bus_pair(channel: str) -> Iterator[tuple[can.BusABC, can.BusABC]]:
    """(master bus, device bus) on one virtual channel, shut down after the test."""
    master = can.Bus(interface="virtual", channel=channel)
    device = can.Bus(interface="virtual", channel=channel)
    yield master, device
    master.shutdown()
    device.shutdown()


@pytest.fixture
def reference_dcf() -> Path:
    """Path of the reference DCF; the test is skipped when it is not there."""
    if not REFERENCE_DCF.is_file():
        pytest.skip(f"reference DCF not found at {REFERENCE_DCF}")
    return REFERENCE_DCF
