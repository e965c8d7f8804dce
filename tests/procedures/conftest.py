"""Fixtures of the cable-robot procedure tests: in-process runs, their results, the simulated
bench behind a run, and one spring calibration shared by the tests that plan with it."""

from __future__ import annotations

import io
import json
import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pytest

import bench.benches.cable_robot
from bench.benches.registry import Simulation
from bench.run_record import EXIT_CODES
from bench.session import RunRequest, run_procedure
from protocols.cia402 import State
from sim.simbench import SimBench

SLIDER_NODE_IDS = (1, 2, 3, 4, 5, 6)

QUICK_CALIBRATION = ("procedure.steps=5", "procedure.move_speed_mm_s=40.0",
                     "procedure.settle_s=0.3", "procedure.average_s=0.3",
                     "procedure.tare_s=0.2", "procedure.pose_average_s=0.3")
"""A short spring calibration: 5 set-points per pass instead of 9, shorter waits."""


@dataclass(frozen=True)
class CableRun:
    """One in-process run: exit code, results.json, run folder, and the simulated bench."""

    code: int
    results: dict
    folder: Path
    sim: SimBench

    def measured(self, name: str) -> float:
        """The value of measurement `name`."""
        return self.results["measurements"][name]["value"]

    def slider_states(self) -> dict[int, State]:
        """CiA 402 state of each virtual slider drive at the end of the run, by node id."""
        return {node: self.sim.device(node).state for node in SLIDER_NODE_IDS}


SIDE_MM = 254.0
NOMINAL_RATES_N_PER_MM = np.array([0.046, 0.055, 0.088])
NOMINAL_REST_MM = np.array([700.0, 700.0, 690.0])


def _check_configuration(sliders_mm: Sequence[float], pose_mm: Sequence[float]) -> None:
    """Travel [40, 320] mm, extensions in (0, 100) mm and P f = 0 of six sliders (mm, l1 then
    l2) holding a pose (mm), with the frame and the nominal springs recomputed from the
    paper's description (no call into the model or the planner)."""
    s, x = np.asarray(sliders_mm, dtype=float), np.asarray(pose_mm, dtype=float)
    assert s.min() >= 40.0 - 1e-9 and s.max() <= 320.0 + 1e-9, s
    v = np.array([[-math.sqrt(3) * SIDE_MM, -SIDE_MM], [math.sqrt(3) * SIDE_MM, -SIDE_MM],
                  [0.0, 2 * SIDE_MM]])
    rails = np.roll(v, -1, axis=0) - v
    rails /= np.linalg.norm(rails, axis=1)[:, None]
    to_pulley = v + s[3:, None] * rails - x
    d = np.linalg.norm(to_pulley, axis=1)
    extension = s[:3] + s[3:] + d - NOMINAL_REST_MM
    assert extension.min() > 0.0 and extension.max() < 100.0, extension
    force = ((NOMINAL_RATES_N_PER_MM * extension / d)[:, None] * to_pulley).sum(axis=0)
    assert np.linalg.norm(force) < 1e-6, force


@pytest.fixture
def check_configuration() -> Callable[[Sequence[float], Sequence[float]], None]:
    """The independent check of a planned configuration (nominal robot)."""
    return _check_configuration


@pytest.fixture
def quick_calibration() -> tuple[str, ...]:
    """`--set`s of a short spring calibration."""
    return QUICK_CALIBRATION


@pytest.fixture
def run_cable(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Callable[..., CableRun]:
    """Run a cable-robot procedure in-process with `--set` overrides; keeps its SimBench."""
    built: list[SimBench] = []
    definition = bench.benches.cable_robot.BENCH

    def build(*args: object) -> Simulation:
        simulation = definition.build_sim(*args)
        built.append(simulation.bench)
        return simulation

    monkeypatch.setattr(bench.benches.cable_robot, "BENCH", replace(definition, build_sim=build))

    def run(procedure: str, *sets: str, seed: int | None = None) -> CableRun:
        record, folder = run_procedure(
            RunRequest(procedure=procedure, sets=sets, out_dir=tmp_path, seed=seed),
            stdin=io.StringIO(), stderr=io.StringIO())
        results = json.loads((folder.path / "results.json").read_text())
        return CableRun(EXIT_CODES[record.outcome], results, folder.path, built[-1])

    return run


@pytest.fixture(scope="session")
def calibration_file(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """The calibration.json of one quick spring calibration of the default robot."""
    out = tmp_path_factory.mktemp("calibration")
    record, folder = run_procedure(
        RunRequest(procedure="spring-calibration", sets=QUICK_CALIBRATION, out_dir=out),
        stdin=io.StringIO(), stderr=io.StringIO())
    assert record.outcome.value == "PASS", record.reason
    yield folder.path / "calibration.json"
