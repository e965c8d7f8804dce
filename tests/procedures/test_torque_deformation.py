"""torque-deformation: the spring-model fit recovers the plant's springs within 3 %, the
zero-load stiffnesses follow the truth within 5 %, the preset repeats within the paper's
limits; a link that strikes its hard stop aborts with both drives disabled.

The runs use a short schedule (three presets, two approaches each) to keep the tests quick.
"""

from __future__ import annotations

import pytest

from procedures.vsa.spring_fit import PARAMETERS
from protocols.cia402 import State

QUICK = ("procedure.preset_fractions=[0.0, 0.95, 1.0]",)


def spring_errors(run) -> dict[str, float]:
    """Relative error of each fitted spring parameter against the plant's."""
    fit, truth = run.results["fits"]["spring_model"], run.results["sim_truth"]
    return {name: fit["values"][fit["names"].index(name)] / truth["spring"][name] - 1.0
            for name in PARAMETERS[truth["spring_kind"]]}


@pytest.mark.parametrize("changes", [
    (),
    ("plant.four_bar.torsion_rate_nm_per_rad=0.23", "plant.four_bar.crank_ratio=0.705"),
    ("dut.spring_kind=sinh", "plant.sinh.rate_per_rad=620"),
    ("plant.power_on_positions_rad=[3.7, -2.2]",),
], ids=["default", "four-bar-changed", "sinh-changed", "drives-powered-up-away-from-zero"])
def test_fit_and_unloaded_stiffness_follow_the_truth(run_vsa, changes) -> None:
    run = run_vsa("torque-deformation", *QUICK, *changes)
    assert run.results["outcome"] != "ABORTED", run.results["reason"]
    assert max(abs(e) for e in spring_errors(run).values()) < 0.03, spring_errors(run)
    for name in ("sigma_max_unloaded", "sigma_min_unloaded"):
        assert run.measured(name) == pytest.approx(run.truth(name), rel=0.05), name
    fit = run.results["fits"]["spring_model"]
    assert all(low < value < high for low, value, high in
               zip(fit["ci95_low"], fit["values"], fit["ci95_high"], strict=True))
    damping = fit["values"][fit["names"].index("link_damping_nm_s_per_rad")]
    assert damping == pytest.approx(0.5, rel=0.03)  # [plant] link_damping_nm_s_per_rad


def test_default_preset_repeats_within_the_papers_limits(run_vsa) -> None:
    run = run_vsa("torque-deformation", *QUICK)
    assert run.code == 0, run.results["reason"]
    measurements = run.results["measurements"]
    assert measurements["preset_max_relative_error"]["high"] == 0.01
    assert measurements["preset_mean_relative_error"]["high"] == 0.0005
    page = (run.folder / "report.html").read_text()
    assert "Torque-deflection family" in page and "Spring-model fit" in page


def test_hard_stop_strike_aborts_with_both_drives_disabled(run_vsa,
                                                          drive_states_on_bus) -> None:
    run = run_vsa("torque-deformation", *QUICK, "plant.link.stop_rad=0.3")
    assert run.code == 3 and "device fault 0x1000" in run.results["reason"]
    assert "link hit its hard stop" in (run.folder / "run.log").read_text()
    assert set(drive_states_on_bus(run.folder).values()) <= {State.SWITCH_ON_DISABLED,
                                                             State.FAULT}


def test_link_beyond_the_procedures_limit_aborts_before_the_stop(run_vsa,
                                                                drive_states_on_bus) -> None:
    run = run_vsa("torque-deformation", *QUICK, "procedure.link_limit_rad=0.3")
    assert run.code == 3 and run.results["reason"].startswith("link angle")
    assert set(drive_states_on_bus(run.folder).values()) == {State.SWITCH_ON_DISABLED}


def test_schedule_without_the_rated_preset_is_bad_input(run_vsa) -> None:
    from bench.config import ConfigError
    with pytest.raises(ConfigError, match="preset_fractions"):
        run_vsa("torque-deformation", "procedure.preset_fractions=[0.0, 0.5]")
