"""The vsa-hd bench: shipped config, nodes, the output encoder through the bus, and the
master's position loop (design margins, and the run-time PID is the discretised design)."""

from __future__ import annotations

import io
import json
import math
import tomllib

import control
import numpy as np
import pytest

from bench.benches.registry import get_bench
from bench.config import merge
from bench.session import RunRequest, run_procedure
from procedures.base import Procedure, RunContext
from procedures.registry import PROCEDURES, ProcedureEntry
from procedures.vsa.dut import VsaDutDescription
from procedures.vsa.position_loop import PositionPid, design_pid
from procedures.vsa.setup import ActuatorParameters, setup_of, start_actuator
from sim.plants.vsa.params import VsaPlantParams
from sim.plants.vsa.plant import AXES

BENCH = get_bench("vsa-hd")
SHIPPED = tomllib.loads(BENCH.default_config.read_text())


def test_shipped_plant_is_the_plant_models_default() -> None:
    assert BENCH.plant_model is VsaPlantParams
    plant = merge(BENCH.plant_defaults(VsaDutDescription(**SHIPPED["dut"])), SHIPPED["plant"])
    assert plant == VsaPlantParams().model_dump(mode="json")


def test_every_dut_key_is_a_plant_key_with_the_same_default() -> None:
    plant = VsaPlantParams().model_dump(mode="json")

    def leaves(document: dict, prefix: str = "") -> dict[str, object]:
        out: dict[str, object] = {}
        for key, value in document.items():
            out.update(leaves(value, f"{prefix}{key}.") if isinstance(value, dict)
                       else {prefix + key: value})
        return out

    described = leaves(BENCH.plant_defaults(VsaDutDescription()))
    simulated = leaves(plant)
    assert {key: simulated.get(key) for key in described} == described
    assert "link_damping_nm_s_per_rad" not in described  # simulated hardware only
    tolerances = set(leaves(VsaDutDescription().model_dump(mode="json"))) - set(described)
    assert tolerances == {"link.gravity_moment_uncertainty"}  # the description's own


def test_nodes_as_built() -> None:
    nodes = SHIPPED["nodes"]
    assert {name: (n["kind"], n["node_id"]) for name, n in nodes.items()} == {
        "motor1": ("epos4", 1), "motor2": ("epos4", 2), "output": ("encoder", 3),
        "clamp_torque": ("force_sensor", 4)}
    assert {name for name, n in nodes.items() if n["kind"] == "epos4"} == set(AXES)
    encoder = VsaPlantParams().output_encoder
    assert nodes["output"]["counts_per_rev"] * nodes["output"]["gear_ratio"] == \
        encoder.counts_per_rev * encoder.gear_ratio  # counts per link turn on both sides


class _LinkMove(Procedure):
    """Move the link to 0.5 rad under the position loop, clamp it there (so it stays through
    the teardown, where the plant's truth is taken) and keep what the encoder says."""

    parameters = ActuatorParameters
    encoder_rad = math.nan

    def run(self, ctx: RunContext) -> None:
        setup = setup_of(ctx)
        actuator = start_actuator(ctx, setup)
        actuator.move_link(0.5, 1.0, setup.link_load().load, mass_hung=True)
        actuator.wait(1.5)
        ctx.prompt("clamp_output", "clamp the output")
        actuator.wait(0.1)
        _LinkMove.encoder_rad = actuator.link_rad


def test_output_encoder_reads_the_link_through_the_bus(monkeypatch: pytest.MonkeyPatch,
                                                       tmp_path) -> None:
    monkeypatch.setitem(PROCEDURES, "test-vsa-link-move", ProcedureEntry(
        "test-vsa-link-move", "vsa-hd", "test probe", f"{__name__}:_LinkMove"))
    record, folder = run_procedure(RunRequest("test-vsa-link-move", out_dir=tmp_path),
                                   stdin=io.StringIO(), stderr=io.StringIO())
    assert record.outcome.value == "PASS", record.reason
    truth = json.loads((folder.path / "results.json").read_text())["sim_truth"]
    assert _LinkMove.encoder_rad == pytest.approx(truth["link_rad"],
                                                  abs=truth["output_encoder_rad_per_count"])
    assert _LinkMove.encoder_rad == pytest.approx(0.5, abs=0.02)  # the plan's aim, as it swings


@pytest.mark.filterwarnings("ignore::UserWarning")  # python-control's margin fallback
def test_position_loop_is_stiff_and_well_damped() -> None:
    nominal = 1.2e-5
    design = design_pid(nominal, 1e-3)
    assert design.phase_margin_deg > 45.0 and design.gain_margin_db > 10.0
    for inertia in (0.5 * nominal, nominal, 3.0 * nominal):
        closed = control.feedback(design.loop(inertia), 1)
        assert np.max(np.abs(control.poles(closed))) < 0.97, inertia
        _, pm, _, _ = control.margin(design.loop(inertia))
        assert pm > 35.0, inertia


def test_run_time_pid_is_the_discretised_controller() -> None:
    design = design_pid(2.0e-5, 1e-3, 50.0)
    errors = 1e-3 * np.sin(np.arange(200) * 0.05) + 1e-4
    pid = PositionPid(design, torque_limit_nm=1e3)
    torques = [pid.torque_nm(e) for e in errors]
    expected = control.forced_response(design.controller(), U=errors).outputs
    assert np.allclose(torques, expected, rtol=1e-9, atol=1e-12)
