"""Fixtures of the cable-robot procedure tests: in-process runs, their results, the simulated
bench behind a run (and, where asked, the end-effector's true path), the short schedules of
the three procedures, the plant's true stiffness at a run's perturbations, and one spring
calibration shared by the tests that plan with it."""

from __future__ import annotations

import io
import json
import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pytest

import bench.benches.cable_robot
from bench.benches.registry import Simulation
from bench.run_record import EXIT_CODES
from bench.session import RunRequest, run_procedure
from models.planning.objectives import Direction, Isotropy, MaxStiffness, Objective
from procedures.cable.rig import SLIDER_NODES
from protocols.cia402 import State
from sim.simbench import SimBench

SLIDER_NODE_IDS = (1, 2, 3, 4, 5, 6)

QUICK_CALIBRATION = ("procedure.steps=5", "procedure.move_speed_mm_s=40.0",
                     "procedure.settle_s=0.3", "procedure.average_s=0.3",
                     "procedure.tare_s=0.2", "procedure.pose_average_s=0.3")
"""A short spring calibration: 5 set-points per pass instead of 9, shorter waits."""
QUICK_MODULATION = ("procedure.settle_s=0.5", "procedure.average_s=0.5",
                    "procedure.move_speed_mm_s=40.0", "procedure.perturbation_directions=6")
"""A short stiffness-modulation: half the default settle and averaging times, six
perturbation forces instead of eight, faster moves between configurations."""
SHORT_CIRCLE = ("procedure.n_points=120", "procedure.dt_s=0.15", "procedure.max_speed_mm_s=40.0",
                "procedure.move_speed_mm_s=40.0", "procedure.settle_s=1.0")
"""A shorter circle-tracking: 120 points 0.15 s apart (18 s a lap instead of 36 s) and a
slider speed limit of 40 mm/s for the stiff plan (20 mm/s cannot follow the faster path)."""
CABLE_SCHEDULES = {"spring-calibration": QUICK_CALIBRATION,
                   "stiffness-modulation": QUICK_MODULATION, "circle-tracking": SHORT_CIRCLE}


@dataclass(frozen=True)
class CableRun:
    """One in-process run: exit code, results.json, run folder, the simulated bench, and the
    end-effector's true path where it was asked for (time s, x m, y m; one row a plant step)."""

    code: int
    results: dict
    folder: Path
    sim: SimBench
    true_path: np.ndarray | None = None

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
def cable_schedules() -> dict[str, tuple[str, ...]]:
    """`--set`s of the short schedule of each cable-robot procedure, by procedure."""
    return CABLE_SCHEDULES


@pytest.fixture
def run_cable(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Callable[..., CableRun]:
    """Run a cable-robot procedure in-process with `--set` overrides; keeps its SimBench and,
    with `true_path=True`, records the end-effector's true position at every plant step."""
    built: list[SimBench] = []
    paths: list[list[tuple[float, float, float]]] = []
    definition = bench.benches.cable_robot.BENCH

    def build(*args: object) -> Simulation:
        simulation = definition.build_sim(*args)
        built.append(simulation.bench)
        if paths:
            plant = simulation.bench.plant
            path = paths[-1]
            plant.add_step_listener(lambda: path.append(
                (plant.time_s, plant.read_sensor("ee_x_m"), plant.read_sensor("ee_y_m"))))
        return simulation

    monkeypatch.setattr(bench.benches.cable_robot, "BENCH", replace(definition, build_sim=build))

    def run(procedure: str, *sets: str, seed: int | None = None, true_path: bool = False
            ) -> CableRun:
        paths[:] = [[]] if true_path else []
        record, folder = run_procedure(
            RunRequest(procedure=procedure, sets=sets, out_dir=tmp_path, seed=seed),
            stdin=io.StringIO(), stderr=io.StringIO())
        results = json.loads((folder.path / "results.json").read_text())
        return CableRun(EXIT_CODES[record.outcome], results, folder.path, built[-1],
                        np.array(paths[0]) if paths else None)

    return run


@dataclass(frozen=True)
class ModulationTruth:
    """The plant's truth of a stiffness-modulation run: its true K (N/mm) where the run
    perturbed the end-effector (`sim_truth.stiffness_checks`) and the paper's measures of it."""

    results: dict

    def stiffness(self, sliders_mm: Sequence[float]) -> np.ndarray:
        """The true K (N/mm) noted at the perturbation of the slider setting nearest
        `sliders_mm` (mm, planner order, as the drives measured them), within 5 mm: a plant
        whose slider zeros or screws differ from the drives' puts it up to a few mm away,
        another configuration is tens of mm away (or the same one: tension-only plans for
        two objectives may coincide)."""
        checks = self.results["sim_truth"]["stiffness_checks"]
        distance = [max(abs(c["slider_positions_mm"][n] - v)
                        for n, v in zip(SLIDER_NODES, sliders_mm, strict=True))
                    for c in checks]
        assert min(distance) < 5.0, distance
        return np.array(checks[int(np.argmin(distance))]["stiffness_matrix_n_per_mm"])

    @staticmethod
    def objective(objective: str, k: np.ndarray, direction_deg: float = 90.0) -> float:
        """The paper's measure of K (N/mm) for an objective (models.planning.objectives;
        direction: the major axis against `direction_deg`), in the unit of the measurement
        ((N/mm)^2 for the maximum)."""
        angle = math.radians(direction_deg)
        measures: dict[str, Objective] = {
            "isotropy": Isotropy(),
            "direction": Direction(direction=(math.cos(angle), math.sin(angle)))}
        return float(measures.get(objective, MaxStiffness()).value(k))

    def of(self, check: Mapping[str, object]) -> float:
        """The true value of a configuration's objective (`fits[key]` of the run), at the
        sliders the run measured there."""
        sliders = check["measured_sliders_mm"]
        assert isinstance(sliders, list) and isinstance(check["objective"], str)
        return self.objective(check["objective"], self.stiffness(sliders))


@pytest.fixture
def modulation_truth() -> type[ModulationTruth]:
    """`ModulationTruth(results)`: the true stiffness of a stiffness-modulation run."""
    return ModulationTruth


@pytest.fixture(scope="session")
def calibration_file(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """The calibration.json of one quick spring calibration of the default robot."""
    out = tmp_path_factory.mktemp("calibration")
    record, folder = run_procedure(
        RunRequest(procedure="spring-calibration", sets=QUICK_CALIBRATION, out_dir=out),
        stdin=io.StringIO(), stderr=io.StringIO())
    assert record.outcome.value == "PASS", record.reason
    yield folder.path / "calibration.json"
