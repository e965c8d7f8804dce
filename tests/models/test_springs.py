"""Spring elements: energy consistency, four-bar geometry, the toggle and the cam at q = 0."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from models.springs import FourBarSpring, SinhSpring, four_bar_angle

# Central differences with step h: truncation ~ h^2 f''' / 6, rounding ~ eps f / h. The steps
# below keep both under the stated relative tolerances.
RTOL = 1e-5


def central(fun, q: float, h: float) -> float:
    """(fun(q + h) - fun(q - h)) / 2h."""
    return float((fun(q + h) - fun(q - h)) / (2.0 * h))


four_bars = st.builds(
    lambda k, r, share: FourBarSpring(k, r, share * r),
    st.floats(0.05, 5.0), st.floats(0.3, 0.95), st.floats(0.1, 0.9))


@settings(max_examples=300, deadline=None)
@given(spring=four_bars, fraction=st.floats(-0.97, 0.97))
@example(spring=FourBarSpring(0.2045, 0.7, 0.1967), fraction=0.0)
@example(spring=FourBarSpring(0.2045, 0.7, 0.1967), fraction=1e-9)
def test_four_bar_torque_and_stiffness_are_derivatives_of_the_energy(spring: FourBarSpring,
                                                                    fraction: float) -> None:
    q = fraction * spring.travel_rad
    h = 1e-6 * min(1.0, (spring.travel_rad - abs(q)) / spring.travel_rad)
    torque, stiffness = float(spring.torque(q)), float(spring.stiffness(q))
    scale_t = abs(torque) + float(spring.stiffness(0.0)) * 1e-3
    assert central(spring.energy, q, h) == pytest.approx(torque, rel=RTOL, abs=RTOL * scale_t)
    assert central(spring.torque, q, h) == pytest.approx(stiffness, rel=RTOL)


@settings(max_examples=200, deadline=None)
@given(a=st.floats(1e-3, 1.0), b=st.floats(1.0, 1000.0), bq=st.floats(-8.0, 8.0))
def test_sinh_torque_and_stiffness_are_derivatives_of_the_energy(a: float, b: float,
                                                                bq: float) -> None:
    spring = SinhSpring(a, b, 10.0 / b)
    q, h = bq / b, 1e-5 / b
    torque = float(spring.torque(q))
    assert central(spring.energy, q, h) == pytest.approx(torque, rel=RTOL, abs=RTOL * a)
    assert central(spring.torque, q, h) == pytest.approx(float(spring.stiffness(q)), rel=RTOL)


def test_sinh_stiffness_grows_with_the_torque_it_carries() -> None:
    spring = SinhSpring(0.0175, 571.0, 0.02)
    q = np.linspace(-0.015, 0.015, 101)
    a, b = spring.torque_scale_nm, spring.rate_per_rad
    np.testing.assert_allclose(spring.stiffness(q) ** 2, (a * b) ** 2 + (b * spring.torque(q)) ** 2,
                               rtol=1e-12)


def test_four_bar_closes_its_loop_on_the_cam_branch() -> None:
    """The rocker tip C stays one coupler length from the crank tip B, B and C on each side."""
    spring = FourBarSpring(1.0, 0.7, 0.2)
    q = np.linspace(-0.999, 0.999, 201) * spring.travel_rad
    beta = four_bar_angle(spring, q)[0]
    r, l1 = spring.crank_ratio, spring.rocker_ratio
    b = np.stack([r * np.cos(q), r * np.sin(q)])
    c = np.stack([1.0 + l1 * np.cos(beta), l1 * np.sin(beta)])
    np.testing.assert_allclose(np.linalg.norm(c - b, axis=0), spring.coupler_ratio, rtol=1e-12)
    assert np.all(np.sign(beta) == np.sign(q)), "the spring winds with the interface angle"


def test_cam_carries_the_linkage_smoothly_through_the_singular_point() -> None:
    spring = FourBarSpring(0.2045, 0.7, 0.1967)
    r, l1, l2 = spring.crank_ratio, spring.rocker_ratio, spring.coupler_ratio
    slope = (math.sqrt(r * l2 / l1) - r) / (1.0 - r)
    beta, d_beta, dd_beta = four_bar_angle(spring, np.array([-1e-7, 0.0, 1e-7]))
    np.testing.assert_allclose(d_beta, slope, rtol=1e-10)
    np.testing.assert_allclose(beta, slope * np.array([-1e-7, 0.0, 1e-7]), rtol=1e-10)
    assert abs(dd_beta[1]) < 1e-12
    assert float(spring.stiffness(0.0)) == pytest.approx(spring.torsion_rate_nm_per_rad * slope**2)


def test_papers_printed_angle_is_the_other_branch_about_its_rest_at_pi() -> None:
    spring = FourBarSpring(1.0, 0.7, 0.2)
    r1, r2, l1 = 1.0, spring.crank_ratio, spring.rocker_ratio
    q = np.linspace(0.01, 0.99, 50) * spring.travel_rad
    d = np.sqrt(r1**2 + r2**2 - 2 * r1 * r2 * np.cos(q))
    printed = (np.arccos((-r1 + r2 * np.cos(q)) / d)
               - np.arccos((l1 * (r1 - r2) - r1 * r2 * (1 - np.cos(q))) / (l1 * d)))
    phi = np.arctan2(r2 * np.sin(q), r1 - r2 * np.cos(q))
    x = four_bar_angle(spring, q)[0] + phi
    np.testing.assert_allclose(printed - np.pi, -(x + phi), atol=1e-12)


def test_four_bar_is_odd_and_its_stiffness_even() -> None:
    spring = FourBarSpring(0.5, 0.6, 0.3)
    q = np.linspace(0.0, 0.99, 50) * spring.travel_rad
    np.testing.assert_allclose(spring.torque(-q), -spring.torque(q), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(spring.stiffness(-q), spring.stiffness(q), rtol=1e-12)
    np.testing.assert_allclose(spring.energy(-q), spring.energy(q), rtol=1e-12)


def test_four_bar_stiffness_rises_without_bound_at_the_toggle() -> None:
    spring = FourBarSpring(0.2045, 0.7, 0.1967)
    margin = np.logspace(-1, -9, 9) * spring.travel_rad
    stiffness = spring.stiffness(spring.travel_rad - margin)
    assert np.all(np.diff(stiffness) > 0.0)
    # near the toggle beta ~ beta_t - c sqrt(margin): sigma ~ margin^-3/2, finite energy
    np.testing.assert_allclose(stiffness[-1] / stiffness[-2], 10**1.5, rtol=1e-3)
    assert np.isfinite(spring.energy(spring.travel_rad))
    assert np.all(np.diff(spring.stiffness(np.linspace(0.0, 0.99, 200) * spring.travel_rad)) > 0)


def test_four_bar_is_undefined_beyond_its_toggle() -> None:
    spring = FourBarSpring(0.2045, 0.7, 0.1967)
    assert np.isnan(spring.torque(spring.travel_rad * 1.001))
    r, reach = spring.crank_ratio, spring.rocker_ratio + spring.coupler_ratio
    open_length = math.sqrt(1.0 + r * r - 2.0 * r * math.cos(spring.travel_rad))
    assert open_length == pytest.approx(reach, rel=1e-12)


@pytest.mark.parametrize("args", [(0.2, 0.7, 0.7), (0.2, 1.0, 0.5), (0.0, 0.7, 0.2),
                                  (0.2, 0.7, 0.0)])
def test_four_bar_rejects_linkages_without_a_toggle(args: tuple[float, float, float]) -> None:
    with pytest.raises(ValueError, match=r"four-bar|torsion rate"):
        FourBarSpring(*args)


def test_sinh_rejects_non_positive_parameters() -> None:
    with pytest.raises(ValueError, match="sinh spring"):
        SinhSpring(0.0175, -1.0, 0.02)


@settings(max_examples=100, deadline=None)
@given(spring=st.one_of(four_bars, st.builds(SinhSpring, st.floats(0.01, 5.0),
                                              st.floats(1.0, 200.0), st.floats(0.01, 0.5))),
       fractions=st.lists(st.floats(-0.97, 0.97), min_size=1, max_size=20))
def test_torque_and_stiffness_in_one_pass_are_torque_and_stiffness(spring, fractions) -> None:
    q = np.array(fractions) * spring.travel_rad
    torque, stiffness = spring.torque_and_stiffness(q)
    np.testing.assert_array_equal(torque, spring.torque(q))
    np.testing.assert_array_equal(stiffness, spring.stiffness(q))
