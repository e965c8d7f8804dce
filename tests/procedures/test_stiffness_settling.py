"""stiffness-settling: T_sigma and the stiffness velocity follow the plant's truth within 5 %
for both spring families, the symmetric presets settle alike (paper Fig. 14), the link stays
put while motor 1 compensates, and a drive fault during the transfer aborts safely."""

from __future__ import annotations

import pytest

from protocols.cia402 import State


@pytest.mark.parametrize("changes", [
    (),
    ("dut.spring_kind=sinh",),
    ("plant.power_on_positions_rad=[-5.1, 4.4]",),
], ids=["four-bar", "sinh", "drives-powered-up-away-from-zero"])
def test_settling_follows_the_truth(run_vsa, changes) -> None:
    run = run_vsa("stiffness-settling", *changes)
    assert run.code == 0, run.results["reason"]
    for name in ("settling_time", "stiffness_velocity", "sigma_max_unloaded",
                 "sigma_min_unloaded"):
        assert run.measured(name) == pytest.approx(run.truth(name), rel=0.05), name
    runs = run.results["fits"]["settling_runs"]
    assert [r["start_rad"] for r in runs] == [run.truth("preset_max_rad"),
                                             -run.truth("preset_max_rad")]
    assert max(r["link_excursion_rad"] for r in runs) < 0.02  # motor 1 compensates


def test_report_shows_the_trajectories(run_vsa) -> None:
    page = (run_vsa("stiffness-settling").folder / "report.html").read_text()
    assert "Stiffness settling trajectories" in page and "settling band" in page
    assert "data:image/svg+xml;base64," in page


def test_drive_fault_during_the_transfer_aborts(run_vsa, drive_states_on_bus) -> None:
    fault = 'sim.faults=[{kind = "drive_fault", node_id = 2, at_s = 7.7, emcy_code = 0x8611}]'
    run = run_vsa("stiffness-settling", fault)
    assert run.code == 3 and "node 2: device fault 0x8611" in run.results["reason"]
    assert set(drive_states_on_bus(run.folder).values()) <= {State.SWITCH_ON_DISABLED,
                                                             State.FAULT}
