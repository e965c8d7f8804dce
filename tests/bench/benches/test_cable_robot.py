"""The cable-robot bench: nodes as shipped, the tracker served in-process only, the plant's
operator-free perturbation force, and the command guard on the bus (property tests)."""

from __future__ import annotations

import io
import math
import threading
import uuid
from collections.abc import Iterator
from dataclasses import dataclass
from typing import ClassVar

import can
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import procedures.registry
from bench.benches.cable_robot import BENCH, build_cable_robot
from bench.busspec import open_bus
from bench.clock import LockstepClock
from bench.config import ConfigError
from bench.node_kinds import build_nodes
from bench.session import RunRequest, load_config, run_procedure, simulated_hardware
from drivers.errors import CanopenError
from drivers.network import MasterNetwork
from drivers.slider import SliderAxis
from models.cable_robot import CableRobotParams, equilibrium, forward_kinetostatics
from procedures.base import (
    NodeRole,
    Procedure,
    ProcedureAbortError,
    ProcedureParameters,
    RunContext,
)
from procedures.cable.guard import ExtensionGuard
from procedures.cable.rig import SLIDER_NODES, CableRig, RigSettings
from procedures.registry import ProcedureEntry
from protocols.cobid import SYNC
from sim.plants.cable.params import CablePlantParams
from sim.plants.cable.plant import CablePlant, split_sliders
from sim.plants.cable.tracker_source import SimulatedTracker

PARK_MM = np.array([211.0, 202.0, 175.0, 180.0, 180.0, 180.0])  # planner order
TRAVEL_MM = (40.0, 320.0)
TRAVEL_M = (0.040, 0.320)
NOMINAL = CableRobotParams()


def run(procedure: str, tmp_path, *sets: str, bus: str | None = None):
    """Run `procedure` in-process; (record, folder)."""
    return run_procedure(RunRequest(procedure=procedure, sets=sets, bus=bus, out_dir=tmp_path),
                         stdin=io.StringIO(), stderr=io.StringIO())


def test_shipped_config_has_six_sliders_the_force_sensor_and_a_true_robot_off_nominal() -> None:
    definition, config = load_config("cable-robot", None, (), None, ProcedureParameters)
    assert definition is BENCH and definition.served_roles == {"tracker": NodeRole.TRACKER}
    sliders = {name: node for name, node in config.nodes.items() if node.kind == "slider"}
    assert [sliders[name].node_id for name in SLIDER_NODES] == [1, 3, 5, 2, 4, 6]
    assert all(node.travel_m == TRAVEL_M for node in sliders.values())
    assert config.nodes["force_sensor"].node_id == 10
    assert config.nodes["force_sensor"].sensor == "cable_force_n"
    robot = config.plant.robot.to_model()
    assert robot.spring_rate_n_per_m != NOMINAL.spring_rate_n_per_m
    assert robot.rest_length_m != NOMINAL.rest_length_m


def test_drive_check_passes_on_the_cable_robot(tmp_path) -> None:
    record, _ = run("drive-check", tmp_path, "bench.name=cable-robot")
    assert record.outcome.value == "PASS", record.reason
    assert record.measurements["drives_enabled"].value == 6
    assert record.sim_truth["spring_rate_2"] == pytest.approx(0.0539)
    assert record.sim_truth["rest_length_3"] == pytest.approx(688.0)


class NodeProbe(Procedure):
    """Notes the nodes it is handed and a tracker frame after a few cycles."""

    seen: ClassVar[dict[str, object]] = {}

    def run(self, ctx: RunContext) -> None:
        for _ in range(20):
            ctx.cycle()
        NodeProbe.seen = {"nodes": dict(ctx.nodes), "frame": ctx.nodes["tracker"].poll()}


def test_an_in_process_run_gets_the_simulated_tracker_as_a_node(
        tmp_path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(procedures.registry.PROCEDURES, "node-probe", ProcedureEntry(
        "node-probe", "cable-robot", "test probe", f"{__name__}:NodeProbe"))
    record, _ = run("node-probe", tmp_path)
    assert record.outcome.value == "PASS", record.reason
    nodes = NodeProbe.seen["nodes"]
    assert isinstance(nodes["tracker"], SimulatedTracker)
    assert all(isinstance(nodes[name], SliderAxis) for name in SLIDER_NODES)
    frame = NodeProbe.seen["frame"]
    plant = CablePlantParams()  # the power-on equilibrium of the true robot, sliders unhomed
    l1, l2 = split_sliders(plant.initial_slider_positions_m)
    equilibrium_m = forward_kinetostatics(plant.robot.to_model(), l1, l2, np.zeros(2))
    assert frame.valid and abs(frame.y_m - equilibrium_m[1]) < 0.002


@pytest.fixture
def served_bench() -> Iterator[str]:
    """A simulated cable robot served in a thread on a fresh virtual channel: its bus spec."""
    spec = f"virtual:cable-bench-{uuid.uuid4().hex[:8]}"
    definition, config = load_config("cable-robot", None, (), None, ProcedureParameters)
    bus = open_bus(spec, config.bench.bitrate)
    sim = definition.build_sim(bus, simulated_hardware(definition, config), False).bench
    stop = threading.Event()
    thread = threading.Thread(target=sim.serve, args=(stop,), daemon=True)
    thread.start()
    yield spec
    stop.set()
    thread.join()
    bus.shutdown()


def test_over_an_external_bus_without_tracker_the_run_is_refused_in_one_line(
        tmp_path, served_bench: str) -> None:
    with pytest.raises(ConfigError) as refused:
        run("circle-tracking", tmp_path, "procedure.n_points=16", bus=served_bench)
    assert str(refused.value).startswith(
        "circle-tracking needs node 'tracker' (motion-capture tracker), which bench "
        "'cable-robot' does not have (it has slider11 (slider)")
    assert not any(tmp_path.iterdir())


def test_a_known_force_moves_the_end_effector_and_notes_the_true_stiffness() -> None:
    plant = CablePlant(CablePlantParams(disturbance={"random_std_n": 0.0}))
    start = np.array([plant.read_sensor("ee_x_m"), plant.read_sensor("ee_y_m")])
    assert plant.operator_action("apply_force:0.8,0") == \
        "force (0.8, 0) N applied to the end-effector"
    for _ in range(4000):
        plant.step(1e-3, (0.0,) * 6)
    moved = np.array([plant.read_sensor("ee_x_m"), plant.read_sensor("ee_y_m")]) - start
    k = np.array(plant.truth()["stiffness_checks"][0]["stiffness_matrix_n_per_mm"]) * 1e3
    predicted = np.linalg.solve(k, [0.8, 0.0])
    assert np.linalg.norm(moved - predicted) < 0.25 * np.linalg.norm(predicted)  # friction
    assert plant.operator_action("remove_force") == "applied force removed"
    assert len(plant.truth()["stiffness_checks"]) == 1
    with pytest.raises(ValueError, match="expected apply_force:<fx_n>,<fy_n>"):
        plant.operator_action("apply_force:1")


# --- the command guard on the bus ------------------------------------------------------

@dataclass
class BusContext:
    """The part of a RunContext a CableRig uses, on a bare lock-step clock."""

    nodes: dict[str, object]
    clock: LockstepClock

    @property
    def cycle_period_s(self) -> float:
        return self.clock.period_s

    @property
    def time_s(self) -> float:
        return self.clock.time_s

    def cycle(self) -> None:
        for node in self.nodes.values():
            if isinstance(node, SliderAxis):
                node.send_rpdos()
        self.clock.cycle()

    def record(self, **signals: float) -> None:
        pass


@dataclass
class LiveBench:
    """A configured cable robot on the bus with a rig, and every frame the master sent."""

    rig: CableRig
    sent: list[can.Message]
    sliders: tuple[SliderAxis, ...]
    plant: CablePlant
    buses: tuple[can.BusABC, ...]


def live_bench() -> LiveBench:
    """Build, configure and enable the cable robot on a fresh virtual channel."""
    definition, config = load_config("cable-robot", None, (), None, ProcedureParameters)
    spec = f"virtual:guard-{uuid.uuid4().hex[:8]}"
    sim_bus, master_bus = open_bus(spec, 1_000_000), open_bus(spec, 1_000_000)
    simulation = build_cable_robot(sim_bus, simulated_hardware(definition, config))
    sim = simulation.bench
    sent: list[can.Message] = []
    network = MasterNetwork(master_bus, on_frame=lambda msg, tx: sent.append(msg) if tx else None,
                            idle=sim.poll)
    nodes = build_nodes(network, config)
    clock = LockstepClock(network, config.bench.cycle_period_s, tuple(nodes.drivers.values()))
    nodes.configure()
    ctx = BusContext({**nodes.drivers, **simulation.served}, clock)
    rig = CableRig(ctx, NOMINAL, RigSettings(), use_tracker=True)
    rig.enable()
    sliders = tuple(nodes.drivers[name] for name in SLIDER_NODES)
    return LiveBench(rig, sent, sliders, sim.plant, (sim_bus, master_bus))


def commands_on_the_bus(bench: LiveBench) -> np.ndarray:
    """The six CSP targets (mm, planner order) in force at every SYNC the master sent."""
    by_cob = {s.rpdos[1].can_id: (k, s) for k, s in enumerate(bench.sliders)}  # CSP's RPDO
    targets = [math.nan] * 6
    rows = []
    for msg in bench.sent:
        if msg.arbitration_id == SYNC:
            rows.append(list(targets))
        elif msg.arbitration_id in by_cob:
            k, slider = by_cob[msg.arbitration_id]
            (increments,) = slider.rpdos[1].unpack(bytes(msg.data))
            targets[k] = slider.geometry.position_m(
                slider.drive.units.increments_to_rad(increments)) * 1e3
    commands = np.array(rows).reshape(-1, 6)
    return commands[~np.isnan(commands).any(axis=1)]


def extensions_mm(commands_mm: np.ndarray, pose_m: np.ndarray | None) -> np.ndarray:
    """Spring extensions (mm) of commands (n, 6) (mm), recomputed from the frame geometry, at
    `pose_m` or, when None, at the nominal model's elastic equilibrium."""
    s = commands_mm * 1e-3
    if pose_m is None:
        result = equilibrium(NOMINAL, s[:, :3], s[:, 3:], (0.0, 0.0))
        assert result.converged.all()
        pose_m = result.position_m
    d_side, sqrt3 = NOMINAL.side_distance_m, math.sqrt(3.0)
    v = np.array([[-sqrt3 * d_side, -d_side], [sqrt3 * d_side, -d_side], [0.0, 2 * d_side]])
    rails = np.roll(v, -1, axis=0) - v
    rails /= np.linalg.norm(rails, axis=1)[:, None]
    pulleys = v + s[:, 3:, None] * rails
    d = np.linalg.norm(pulleys - np.asarray(pose_m).reshape(-1, 1, 2), axis=-1)
    return (s[:, :3] + s[:, 3:] + d - np.asarray(NOMINAL.rest_length_m)) * 1e3


def drive(bench: LiveBench, start_mm: np.ndarray, velocity_mm_s: np.ndarray,
          cycles: int) -> None:
    """Move to start, then drift at velocity every cycle, until a limit stops it."""
    rig = bench.rig
    try:
        rig.move_to(start_mm * 1e-3, 0.045)
        for k in range(1, cycles + 1):
            rig.command((start_mm + velocity_mm_s * k * rig.ctx.cycle_period_s) * 1e-3)
            rig.cycle()
    except (CanopenError, ProcedureAbortError):  # refused, or a monitor stopped it
        pass


offsets_mm = st.lists(st.one_of(st.floats(-45.0, 45.0), st.sampled_from([-180.0, 150.0])),
                      min_size=6, max_size=6)
velocities_mm_s = st.lists(st.floats(-60.0, 60.0), min_size=6, max_size=6)
GUARD_SETTINGS = settings(max_examples=8, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])


def assert_within_limits(commands: np.ndarray, pose_m: np.ndarray | None) -> None:
    assert len(commands) > 0
    assert commands.min() >= TRAVEL_MM[0] - 1e-6 and commands.max() <= TRAVEL_MM[1] + 1e-6
    e = extensions_mm(commands, pose_m)
    assert e.min() > 0.0 and e.max() < NOMINAL.max_spring_extension_m * 1e3


@GUARD_SETTINGS
@given(start=offsets_mm, velocity=velocities_mm_s, cycles=st.integers(10, 300))
def test_no_command_outside_travel_or_extension_reaches_the_bus(start, velocity, cycles) -> None:
    bench = live_bench()
    try:
        drive(bench, PARK_MM + np.array(start), np.array(velocity), cycles)
        assert_within_limits(commands_on_the_bus(bench), None)
    finally:
        for bus in bench.buses:
            bus.shutdown()


@GUARD_SETTINGS
@given(start=offsets_mm, velocity=velocities_mm_s, cycles=st.integers(10, 300))
def test_with_the_end_effector_clamped_extensions_are_checked_at_the_clamp(
        start, velocity, cycles) -> None:
    bench = live_bench()
    try:
        bench.plant.operator_action("clamp_end_effector")
        clamp_m = np.array([bench.plant.read_sensor("ee_x_m"), bench.plant.read_sensor("ee_y_m")])
        bench.rig.guard.clamp_m = clamp_m
        drive(bench, PARK_MM + np.array(start), np.array(velocity), cycles)
        assert_within_limits(commands_on_the_bus(bench), clamp_m)
    finally:
        for bus in bench.buses:
            bus.shutdown()


def test_a_refused_command_sends_nothing() -> None:
    bench = live_bench()
    try:
        before = len(bench.sent)
        rig = bench.rig
        target = rig.target_m.copy()
        with pytest.raises(CanopenError, match="slider step between commands"):
            rig.command(target + 0.001)
        outside = target.copy()
        outside[3] = 0.330
        with pytest.raises(CanopenError, match="slider position 330 mm"):
            rig.command(outside)
        assert len(bench.sent) == before
        target[0] += 0.0002  # 0.2 mm: within the step limit
        rig.command(target)
        rig.cycle()
        assert len(bench.sent) > before
    finally:
        for bus in bench.buses:
            bus.shutdown()


def test_the_guard_refuses_over_extension_at_the_equilibrium_and_slack_at_the_clamp() -> None:
    guard = ExtensionGuard(NOMINAL, (0.04, 0.32), 1.0, 0.001, PARK_MM * 1e-3)
    assert guard.check(PARK_MM * 1e-3) == pytest.approx([0.0544, 0.0455, 0.0284], abs=5e-4)
    over = PARK_MM * 1e-3 + [0.100, 0.0, 0.0, 0.0, 0.0, 0.0]  # the pose follows: 108.1 mm
    with pytest.raises(CanopenError, match=r"cable 1 spring extension 108\.\d+ mm exceeds the "
                                           r"safety limit \[1, 99\] mm"):
        guard.check(over)
    guard.clamp_m = guard.pose_m.copy()
    slack = PARK_MM * 1e-3 - [0.0, 0.0, 0.030, 0.0, 0.0, 0.0]  # 28.4 mm - 30 mm at the clamp
    with pytest.raises(CanopenError, match=r"cable 3 spring extension -1\.\d+ mm"):
        guard.check(slack)
    assert guard.last_m == pytest.approx(PARK_MM * 1e-3)


def test_the_sliders_power_up_off_their_switches_and_home_before_they_move() -> None:
    """Incremental encoders read 0 wherever the sliders powered up (a few mm off their home
    switches); after the rig's enable every slider reads its true rail position."""
    plant = CablePlantParams()
    switches_mm = np.array(plant.home_switches_m)[[0, 2, 4, 1, 3, 5]] * 1e3  # planner order
    power_up_mm = np.array(plant.initial_slider_positions_m)[[0, 2, 4, 1, 3, 5]] * 1e3
    assert np.abs(power_up_mm - switches_mm).min() >= 3.0  # not where the drives read zero_m
    bench = live_bench()
    try:
        true_mm = np.array([bench.plant.truth()["slider_positions_mm"][name]
                            for name in SLIDER_NODES])
        assert bench.rig.positions_m() * 1e3 == pytest.approx(true_mm, abs=0.01)
        assert true_mm == pytest.approx(switches_mm, abs=0.05)  # held where they homed
        homing = [msg for msg in bench.sent if msg.arbitration_id in range(0x601, 0x607)
                  and bytes(msg.data[:5]) == b"\x2f\x98\x60\x00\x15"]  # 0x6098 = 21
        assert len(homing) == 6
    finally:
        for bus in bench.buses:
            bus.shutdown()
