"""The VSA-HD procedures characterise the actuator on the bench, not the one in [dut]: with a
plant-only override (the simulated actuator differs from its description: load, gear ratio,
springs, motor limits) every run either ends with its figures within 5 % of the plant's truth,
or FAILs with a reason that names the inconsistency; none PASSes with a figure more than 5 %
off, and none aborts. The cheap cases (those found at the first sweep or preset move) run in
the default suite, the rest under the `slow` marker (each a whole schedule).
"""

from __future__ import annotations

import pytest

from models.vsa import DATASHEET_UNITS

QUICK_DEFORMATION = ("procedure.preset_fractions=[0.0, 0.95, 1.0]",)
FIGURES = {
    "torque-deformation": ("sigma_max_unloaded", "sigma_min_unloaded"),
    "stiffness-settling": ("sigma_max_unloaded", "sigma_min_unloaded", "settling_time",
                           "stiffness_velocity"),
    "vsa-datasheet": tuple(DATASHEET_UNITS),
}
"""The figures of each procedure that the plant's truth has."""

FAILS = {
    "test-mass": (("plant.link.test_mass_kg=3.0",), "gravity moment"),
    "mass-arm": (("plant.link.mass_arm_m=0.22",), "gravity moment"),
    "harmonic-ratio": (("plant.harmonic_ratio=120",), "gravity moment"),
    "stage-ratio": (("plant.stage_ratio=2.0",), "gravity moment"),
    "spring-family": (("plant.spring_kind=sinh",), "the springs differ from [dut]"),
}
"""Overrides the procedures must find, and what their FAIL reason says."""
FOLLOWS = {
    "torsion-rate": ("plant.four_bar.torsion_rate_nm_per_rad=0.18",),
    "four-bar-geometry": ("plant.four_bar.crank_ratio=0.69", "plant.four_bar.rocker_ratio=0.205"),
    "motor1-limit": ("plant.motor1.max_torque_nm=0.07",),
    "motor2-limit": ("plant.motor2.max_torque_nm=0.10",),
    "test-mass-within-tolerance": ("plant.link.test_mass_kg=4.97",),
}
"""Overrides within what the procedures measure: their figures must follow the truth."""


def schedule(procedure: str, short_datasheet: tuple[str, ...]) -> tuple[str, ...]:
    """The short schedule each procedure runs here."""
    return {"torque-deformation": QUICK_DEFORMATION, "stiffness-settling": (),
            "vsa-datasheet": short_datasheet}[procedure]


def measured(run, procedure: str) -> dict[str, float]:
    """Every figure of `procedure` that the run measured, by name."""
    return {name: m["value"] for name, m in run.results["measurements"].items()
            if name in FIGURES[procedure]}


def _cases() -> list[object]:
    cases = []
    for procedure in FIGURES:
        for name, (sets, reason) in FAILS.items():
            cheap = procedure != "vsa-datasheet" or name == "harmonic-ratio"
            cases.append(pytest.param(procedure, sets, reason, id=f"{procedure}-{name}",
                                      marks=() if cheap else pytest.mark.slow))
        for name, sets in FOLLOWS.items():
            cases.append(pytest.param(procedure, sets, None, id=f"{procedure}-{name}",
                                      marks=pytest.mark.slow))
    return cases


@pytest.mark.parametrize(("procedure", "sets", "reason"), _cases())
def test_a_bench_that_differs_from_its_description_is_measured_or_fails_saying_so(
        run_vsa, short_datasheet, pass_only_on_truth, procedure: str, sets: tuple[str, ...],
        reason: str | None) -> None:
    run = run_vsa(procedure, *schedule(procedure, short_datasheet), *sets)
    assert run.results["outcome"] != "ABORTED", run.results["reason"]
    pass_only_on_truth(run.results, measured(run, procedure), run.results["sim_truth"],
                       FIGURES[procedure])
    if reason is not None:
        assert run.code == 1 and reason in run.results["reason"], run.results["reason"]
        assert run.results["failures"] and run.results["not_measured"]
        assert "not measured" in (run.folder / "report.html").read_text()
    else:
        assert run.code == 0, run.results["reason"]


def test_the_gravity_check_measures_the_load_it_finds(run_vsa) -> None:
    run = run_vsa("torque-deformation", *QUICK_DEFORMATION, "plant.link.test_mass_kg=3.0")
    check = run.results["fits"]["gravity_moment"]
    true_moment = run.truth("gravity_moment_nm")
    assert check["measured_nm"] == pytest.approx(true_moment, rel=0.01)
    low, high = check["ci95_nm"]
    assert low <= true_moment <= high
    assert check["described_nm"] == pytest.approx(9.916, rel=1e-3)


def test_a_spring_mismatch_stops_the_preset_move_and_goes_back(run_vsa) -> None:
    run = run_vsa("torque-deformation", *QUICK_DEFORMATION, "plant.spring_kind=sinh")
    assert "went back" in run.results["reason"]
    # the sinh springs carry their rating 40 N m at 15 mrad (q2 about 3 rad): the monitor
    # stops long before, and the actuator ends relaxed
    assert run.truth("link_rad") == pytest.approx(0.0, abs=0.05)
