"""vsa-datasheet end to end: Table I against the plant's truth and the paper, for the default
actuator and for changed springs (both families) and loads; the abort paths.

Tolerances are the acceptance's: 5 % of the plant's truth, 25 % of the paper's Table I
(default actuator only), spring parameters within 3 %. The variants run a shorter schedule
(tests/conftest.py SHORT_DATASHEET).
"""

from __future__ import annotations

import io
import os
import signal
import tomllib
from pathlib import Path

import pytest

import procedures.vsa_datasheet as vsa_datasheet
from bench.cli import main
from bench.clock import LockstepClock
from bench.context import BenchContext
from bench.session import RunRequest, run_procedure
from benchmarks.interval_coverage import SCHEDULES
from models.vsa import DATASHEET_UNITS
from procedures.base import ProcedureAbortError
from procedures.vsa.spring_fit import PARAMETERS
from procedures.vsa.table_i import TABLE_I
from protocols.cia402 import State

DISABLED = {State.SWITCH_ON_DISABLED, State.FAULT}
INTERRUPT_AT_CYCLE = 12_000
"""Ctrl-C lands 12 simulated s into the datasheet, in the middle of its sweeps."""
BINDING_LIMITS = ("plant.motor1.max_torque_nm=0.2", "plant.motor2.max_torque_nm=0.10")
"""Motor 1's amplifier above its drive's torque limit (0x6072: 0.1 N m, which then binds),
motor 2's below its drive's: it binds in the direction whose load raises the springs'
preload, before motor 1 does (issue 11, item 4)."""
PLATEAU_TOLERANCE = 0.005
"""tau_M and sigma_M against the truth: the plateau is held where a loop has been saturated
for 20 cycles, a little past the first motor's limit (0.2 % past it with motor 2's)."""


def assert_follows_truth(run, truth_tolerance: float = 0.05) -> None:
    """Every datasheet figure within the tolerance of the plant's truth, springs within 3 %."""
    for name in DATASHEET_UNITS:
        assert run.measured(name) == pytest.approx(run.truth(name), rel=truth_tolerance), name
    fit = run.results["fits"]["spring_model"]
    spring = run.results["sim_truth"]["spring"]
    for name in PARAMETERS[run.results["sim_truth"]["spring_kind"]]:
        assert fit["values"][fit["names"].index(name)] == pytest.approx(spring[name],
                                                                       rel=0.03), name


def test_default_datasheet_matches_truth_and_paper(default_datasheet) -> None:
    run = default_datasheet
    assert run.code == 0, run.results["reason"]
    assert_follows_truth(run)
    for name, paper in TABLE_I.items():
        assert run.measured(name) == pytest.approx(paper, rel=0.25), name
    for name, unit in DATASHEET_UNITS.items():
        assert run.results["measurements"][name]["unit"] == unit
    stats = run.results["cycle_stats"]
    assert stats["clock"] == "lockstep" and stats["count"] > 30_000


def test_default_report_puts_the_measured_row_next_to_the_paper(default_datasheet) -> None:
    page = (default_datasheet.folder / "report.html").read_text()
    for heading in ("Datasheet against the paper (Table I)", "Torque-deflection family",
                    "Stiffness range vs load", "Spring-model fit",
                    "Stiffness settling trajectories", "Maximum torque and stiffness"):
        assert heading in page
    assert "paper: Catalano" in page and page.count("data:image/svg+xml;base64,") == 5


@pytest.mark.parametrize("changes", [
    ("plant.four_bar.torsion_rate_nm_per_rad=0.18",),
    ("plant.four_bar.crank_ratio=0.69", "plant.four_bar.rocker_ratio=0.205"),
    ("dut.link.test_mass_kg=3.5", "dut.link.mass_arm_m=0.25"),
    ("dut.spring_kind=sinh",),
    ("dut.spring_kind=sinh", "plant.sinh.rate_per_rad=500", "plant.sinh.torque_scale_nm=0.02"),
    ("plant.power_on_positions_rad=[3.7, -2.2]",),
], ids=["four-bar-rate", "four-bar-geometry", "load", "sinh", "sinh-changed",
        "drives-powered-up-away-from-zero"])
def test_figures_follow_the_changed_truth(run_vsa, short_datasheet, changes) -> None:
    run = run_vsa("vsa-datasheet", *short_datasheet, *changes)
    # the sinh preset range is 1.05 rad: the paper's 0.05 % mean repeatability is ~2 motor
    # increments there, so only the four-bar runs must PASS; every run must finish
    assert run.results["outcome"] != "ABORTED", run.results["reason"]
    if "dut.spring_kind=sinh" not in changes:
        assert run.code == 0, run.results["reason"]
    assert_follows_truth(run)


def test_drive_fault_mid_sweep_aborts_with_both_drives_disabled(run_vsa,
                                                                drive_states_on_bus) -> None:
    fault = 'sim.faults=[{kind = "drive_fault", node_id = 1, at_s = 4.0, emcy_code = 0x2310}]'
    run = run_vsa("vsa-datasheet", fault)
    assert run.code == 3 and run.results["outcome"] == "ABORTED"
    assert "node 1: device fault 0x2310" in run.results["reason"]
    assert set(drive_states_on_bus(run.folder).values()) <= DISABLED
    for name in ("config.toml", "results.json", "signals.parquet", "trace.asc",
                 "signals.rrd", "run.log", "report.html"):
        assert (run.folder / name).stat().st_size > 0, name
    assert 3_900 <= run.results["cycle_stats"]["count"] <= 5_000


def test_interrupt_aborts_with_both_drives_disabled(run_vsa, drive_states_on_bus,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    cycle = LockstepClock.cycle

    def cycle_then_ctrl_c(clock: LockstepClock) -> None:  # a real SIGINT, mid-run, at the
        cycle(clock)                                      # same cycle however loaded we are
        if clock.count == INTERRUPT_AT_CYCLE:
            os.kill(os.getpid(), signal.SIGINT)

    monkeypatch.setattr(LockstepClock, "cycle", cycle_then_ctrl_c)
    # the extra --set keeps this run apart from the cached default run
    run = run_vsa("vsa-datasheet", "sim.seed=1")
    assert run.code == 3 and run.results["reason"].startswith("interrupted")
    assert set(drive_states_on_bus(run.folder).values()) <= DISABLED
    assert (run.folder / "signals.parquet").stat().st_size > 0


def test_progress_does_not_say_the_output_is_clamped_before_the_operator_did(
        monkeypatch: pytest.MonkeyPatch, tmp_path) -> None:
    """The deformation and settling tests are skipped, the run stops at the clamp prompt."""
    events: list[tuple[str, str]] = []
    progress = BenchContext.progress

    def noted_progress(ctx: BenchContext, fraction: float, step: str) -> None:
        events.append(("progress", step))
        progress(ctx, fraction, step)

    def stop_at_prompt(ctx: BenchContext, action: str, message: str, hold=None) -> str:
        events.append(("prompt", action))
        raise ProcedureAbortError("the test stops at the first prompt")

    monkeypatch.setattr(vsa_datasheet, "run_schedule", lambda *args, **kwargs: [])
    monkeypatch.setattr(vsa_datasheet, "run_settling", lambda *args, **kwargs: None)
    monkeypatch.setattr(BenchContext, "progress", noted_progress)
    monkeypatch.setattr(BenchContext, "prompt", stop_at_prompt)
    record, _ = run_procedure(RunRequest("vsa-datasheet", out_dir=tmp_path),
                              stdin=io.StringIO(), stderr=io.StringIO())
    assert record.reason == "the test stops at the first prompt"
    clamp = events.index(("prompt", "clamp_output"))
    assert not any("clamped" in step for kind, step in events[:clamp] if kind == "progress")


@pytest.mark.slow
def test_the_truth_where_the_drive_limits_bind_is_the_measured_plateau(run_vsa) -> None:
    run = run_vsa("vsa-datasheet", *SCHEDULES["vsa-datasheet"], *BINDING_LIMITS)
    assert run.code == 0, run.results["reason"]
    fit = run.results["fits"]["sigma_max"]
    plateaus = {plateau["limited_by"]: plateau
                for plateau in (fit["positive_plateau"], fit["negative_plateau"])}
    assert set(plateaus) == {"motor 1", "motor 2"}, plateaus
    # tau_M is the smaller plateau, motor 2's, and the truth's (models.vsa.datasheet: the
    # first motor at its limit, with each motor's amplifier and drive limit the smaller)
    assert run.measured("tau_max") == abs(plateaus["motor 2"]["torque_nm"])
    assert run.measured("tau_max") == pytest.approx(run.truth("tau_max"), rel=PLATEAU_TOLERANCE)
    # motor 1's plateau is its drive's torque limit through the gears, not its amplifier's
    nodes = tomllib.loads((run.folder / "config.toml").read_text())["nodes"]
    truth = run.results["sim_truth"]
    gears = truth["stage_ratio"] * (truth["harmonic_ratio"] + 1.0)
    assert abs(plateaus["motor 1"]["torque_nm"]) == pytest.approx(
        nodes["motor1"]["max_torque_nm"] * gears, rel=0.001)
    # sigma_M: the larger of the two plateaus' stiffnesses on both sides
    assert run.measured("sigma_max") == max(p["value_nm_per_rad"] for p in plateaus.values())
    low, high = fit["ci95_nm_per_rad"]
    assert low <= run.truth("sigma_max") <= high
    assert run.measured("sigma_max") == pytest.approx(run.truth("sigma_max"),
                                                      rel=PLATEAU_TOLERANCE)


def test_a_gear_ratio_beyond_the_simulated_hardware_is_refused_before_the_run(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out = tmp_path / "runs"
    code = main(["run", "vsa-datasheet", "--out", str(out), "--set", "plant.harmonic_ratio=1e9"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith("bench: error: 'plant.harmonic_ratio' = 1000000000.0: must be <= ")
    assert err.count("\n") == 1 and not out.exists()
