"""Sweep designs: grid x samples x seeds, stable point keys, and bad designs named."""

from __future__ import annotations

from pathlib import Path

import pytest

from bench.config import ConfigError
from bench.sweep.design import (
    SweepDesign,
    design_from_file,
    design_from_options,
    parse_grid,
    with_options,
)


def test_grid_samples_and_seeds_multiply_and_every_point_is_named_for_good() -> None:
    design = design_from_options(
        "torque-deformation", sets=["procedure.approaches=1"],
        grid=["plant.harmonic_ratio=100.0,120.0", "plant.spring_kind='four_bar','sinh'"],
        sample=["plant.link.test_mass_kg=uniform(3, 7)"], samples=2, seeds=3, design_seed=5)
    points = design.points()
    assert len(points) == 2 * 2 * 2 * 3
    assert len({p.key for p in points}) == len(points)
    assert [p.key for p in points] == [p.key for p in design.points()]  # stable
    first = points[0]
    assert first.sets[0] == "procedure.approaches=1" and first.seed == 0
    assert "plant.harmonic_ratio=100.0" in first.sets and "plant.spring_kind=\"four_bar\"" in \
        first.sets
    masses = {p.parameters["plant.link.test_mass_kg"] for p in points}
    assert len(masses) == 2 and all(3.0 <= m <= 7.0 for m in masses)
    assert [p.seed for p in points[:3]] == [0, 1, 2]


def test_grid_values_are_toml_literals_arrays_included() -> None:
    assert parse_grid("plant.robot.spring_rate_n_per_m=[40.0,65.0,80.0],[41.0,66.0,81.0]") == (
        "plant.robot.spring_rate_n_per_m", ([40.0, 65.0, 80.0], [41.0, 66.0, 81.0]))


@pytest.mark.parametrize(("options", "message"), [
    ({"grid": ["plant.x"]}, "--grid 'plant.x': expected KEY=V1,V2,..."),
    ({"grid": ["plant.x=four_bar"]}, "the values are not TOML literals"),
    ({"sample": ["plant.x=gauss(1,2)"]}, "expected uniform(a,b), loguniform(a,b)"),
    ({"sample": ["plant.x=uniform(2,1)"]}, "need low < high"),
    ({"sample": ["plant.x=loguniform(0,1)"]}, "loguniform needs low > 0"),
    ({"sample": ["plant.x=normal(1,0)"]}, "standard deviation must be > 0"),
    ({"grid": ["plant.x=1,2"], "sample": ["plant.x=uniform(0,1)"]},
     "plant.x: both gridded and sampled"),
    ({"seeds": 0}, "a sweep needs seeds >= 1"),
])
def test_a_bad_design_is_named(options: dict, message: str) -> None:
    arguments = {"sets": [], "grid": [], "sample": [], "samples": 1, "seeds": 1,
                 "design_seed": 0, **options}
    with pytest.raises(ConfigError) as raised:
        design_from_options("drive-check", **arguments)
    assert message in str(raised.value)


def test_a_sweep_file_describes_the_same_design(tmp_path: Path) -> None:
    path = tmp_path / "sweep.toml"
    path.write_text('procedure = "spring-calibration"\nsets = ["procedure.steps=5"]\n'
                    'seeds = 4\n[grid]\n"plant.tracker.noise_std_m" = [0.0002, 0.001]\n')
    assert design_from_file(path) == SweepDesign(
        "spring-calibration", ("procedure.steps=5",),
        {"plant.tracker.noise_std_m": (0.0002, 0.001)}, seeds=4)
    path.write_text('procedure = "drive-check"\nseedz = 4\n')
    with pytest.raises(ConfigError, match="unknown key 'seedz'"):
        design_from_file(path)


def test_options_given_with_a_sweep_file_go_over_it(tmp_path: Path) -> None:
    path = tmp_path / "sweep.toml"
    path.write_text('procedure = "drive-check"\nsets = ["procedure.settle_s=0.02"]\n'
                    'seeds = 3\n[grid]\n"procedure.csp_move_rad" = [0.5, 1.0]\n'
                    '[sample]\n"plant.coulomb_nm" = "uniform(0.0005, 0.002)"\n')
    design = with_options(design_from_file(path), sets=["procedure.cst_push_s=0.02"],
                          grid=["plant.coulomb_nm=0.001,0.002"], sample=[], samples=None,
                          seeds=2, design_seed=None)
    assert design.sets == ("procedure.settle_s=0.02", "procedure.cst_push_s=0.02")
    assert design.grid == {"procedure.csp_move_rad": (0.5, 1.0),
                           "plant.coulomb_nm": (0.001, 0.002)}
    assert design.sample == {} and design.seeds == 2 and len(design.points()) == 8
