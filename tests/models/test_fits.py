"""Line fits recover slope and intercept with honest standard errors."""

import numpy as np
import pytest

from models.fits import fit_line, normal95, student_t95


def test_exact_line_has_zero_uncertainty() -> None:
    x = np.linspace(0.0, 1.0, 11)
    fit = fit_line(x, 3.0 * x - 2.0)
    assert fit.slope == pytest.approx(3.0) and fit.intercept == pytest.approx(-2.0)
    assert fit.slope_stderr == pytest.approx(0.0, abs=1e-12) and fit.samples == 11


def test_standard_error_matches_the_scatter_of_repeated_fits() -> None:
    rng = np.random.default_rng(1)
    x = np.linspace(0.0, 2.0, 50)
    fits = [fit_line(x, 1.5 * x + 0.2 + rng.normal(0.0, 0.1, x.size)) for _ in range(400)]
    slopes = np.array([f.slope for f in fits])
    assert slopes.mean() == pytest.approx(1.5, abs=0.01)
    assert np.mean([f.slope_stderr for f in fits]) == pytest.approx(slopes.std(), rel=0.1)


def test_too_few_points() -> None:
    with pytest.raises(ValueError, match=">= 3 matching points"):
        fit_line(np.array([0.0, 1.0]), np.array([0.0, 1.0]))


def test_correlated_residuals_widen_the_interval_to_cover_the_truth() -> None:
    from models.fits import correlation_inflation, fit_linear
    rng = np.random.default_rng(2)
    assert correlation_inflation(rng.normal(size=4000)) == pytest.approx(1.0, abs=0.15)
    x = np.linspace(0.0, 1.0, 2000)
    design = np.column_stack([x, np.ones_like(x)])
    covered, inflations = 0, []
    for _ in range(200):  # AR(1) noise, phi = 0.9: variance inflation (1 + phi) / (1 - phi) = 19
        noise = np.zeros(x.size)
        white = rng.normal(size=x.size)
        for i in range(1, x.size):
            noise[i] = 0.9 * noise[i - 1] + white[i]
        fit = fit_linear(design, 2.0 * x + 0.01 * noise)
        low, high = fit.interval95(0)
        covered += low <= 2.0 <= high
        inflations.append(fit.inflation)
    assert np.median(inflations) == pytest.approx(19.0, rel=0.3)
    assert covered / 200 >= 0.9


@pytest.mark.parametrize(("dof", "factor"), [(1, 12.7062), (2, 4.3027), (5, 2.5706),
                                             (30, 2.0423), (0, 12.7062)])
def test_student_factor_is_the_tabulated_two_sided_95_percent_value(dof: int,
                                                                    factor: float) -> None:
    assert student_t95(dof) == pytest.approx(factor, abs=1e-4)


def test_normal_factor_is_1_96() -> None:
    assert normal95() == pytest.approx(1.95996, abs=1e-5)
