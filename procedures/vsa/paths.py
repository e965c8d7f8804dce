"""Motion plans of the VSA-HD procedures, from the nominal model (models.vsa).

A plan is a per-cycle reference for both motors (th1, th2 after the first stage, rad) with
the loops' torque feed-forward (N m at the motor shafts): the static holding torques of the
model (Equilibrium.motor_torques_nm) plus each rotor's inertia times its planned
acceleration. Plans are smooth (minimum-jerk blends), so they excite neither the link's
pendulum nor the springs.

Torque-deformation sweep (`sweep_plan`): with the test mass hung, the load torque on the link
is tau = -M g r sin q, so a torque cycle 0 -> +A -> 0 -> -A -> 0 is a link-angle cycle; motor
1 goes where the model holds the link at q(tau) under tau (exact eq. 21 under load). Each leg
is paced along a path length that weighs the link angle by `link_pace_rad_s` and motor 1's
link-equivalent angle th1 / (N + 1) by `motor_pace_rad_s`: near zero torque on a soft preset
the spring deflects far while the link hardly moves (motor pace binds), near the toggle the
link moves while the spring hardly deflects (link pace binds). The link pace keeps the link
close enough to its static plan that the springs stay clear of their toggle; the analysis
(procedures.vsa.dynamics) accounts for the rest of the link's dynamics. The legs start and end
at zero torque, at rest: an element whose stiffness rises steeply away from zero load (the
sinh element) is soft only there, and crossing that zone at a leg's full speed would snap the
link through it and leave it ringing on the stiff spring beyond.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from models import vsa

MIN_JERK_PEAK = 1.875
"""Peak over mean speed of a minimum-jerk blend."""


def minimum_jerk(fraction: np.ndarray) -> np.ndarray:
    """Minimum-jerk blend 10 s^3 - 15 s^4 + 6 s^5 of `fraction` in [0, 1] (no unit)."""
    s = np.clip(fraction, 0.0, 1.0)
    return s**3 * (10.0 + s * (-15.0 + 6.0 * s))


@dataclass(frozen=True)
class Plan:
    """Per-cycle references: th1_rad, th2_rad (after the stage, rad), feedforward_nm (n x 2,
    N m at the shafts) and its rotor-inertia part inertial_nm (n x 2)."""

    th1_rad: np.ndarray
    th2_rad: np.ndarray
    feedforward_nm: np.ndarray
    inertial_nm: np.ndarray

    def back_from(self, index: int) -> Plan:
        """Samples `index` down to 0: back along the plan's own path to its start."""
        back = slice(index, None, -1)
        return Plan(self.th1_rad[back], self.th2_rad[back], self.feedforward_nm[back],
                    self.inertial_nm[back])

    def from_th1(self, th1_rad: float) -> Plan:
        """The plan starting at motor 1 angle `th1_rad` (rad) instead of its own start, the
        difference blended out over its length (minimum jerk)."""
        n = len(self.th1_rad)
        fade = 1.0 - minimum_jerk(np.arange(1, n + 1) / n)
        return replace(self, th1_rad=self.th1_rad + (th1_rad - self.th1_rad[0]) * fade)


def _plan(model: vsa.VsaParams, th1: np.ndarray, th2: np.ndarray,
          holding_nm: tuple[np.ndarray, np.ndarray], dt_s: float) -> Plan:
    """The plan of the references th1, th2 (rad) with the holding torques plus rotor inertia
    times the planned shaft acceleration as its feed-forward (n x 2, N m)."""
    inertial = np.column_stack([
        motor.rotor_inertia_kg_m2 * np.gradient(np.gradient(path, dt_s), dt_s)
        * model.stage_ratio for path, motor in ((th1, model.motor1), (th2, model.motor2))])
    return Plan(th1, th2, np.column_stack(holding_nm) + inertial, inertial)


def preset_plan(model: vsa.VsaParams, th2_from_rad: float, th2_to_rad: float,
                duration_s: float, dt_s: float) -> Plan:
    """Preset move th2_from -> th2_to (rad) in `duration_s` (s), motor 1 holding the unloaded
    link at 0 rad (motor1_for_link, exact eq. 21), one sample per cycle of `dt_s` (s)."""
    n = max(1, round(duration_s / dt_s))
    th2 = th2_from_rad + (th2_to_rad - th2_from_rad) * minimum_jerk(np.arange(1, n + 1) / n)
    eq = vsa.equilibrium(model, 0.0, th2)
    th1 = -model.harmonic_ratio * eq.c_rad
    return _plan(model, th1, th2, eq.motor_torques_nm, dt_s)


def link_plan(model: vsa.VsaParams, load: vsa.LinkLoad, mass_hung: bool, preset_rad: float,
              link_from_rad: float, link_to_rad: float, duration_s: float, dt_s: float) -> Plan:
    """Link move link_from -> link_to (rad) in `duration_s` (s) at preset th2 (rad), motor 1
    holding the link against gravity (bar, and test mass when hung) on the way."""
    n = max(1, round(duration_s / dt_s))
    link = link_from_rad + (link_to_rad - link_from_rad) * minimum_jerk(np.arange(1, n + 1) / n)
    eq = vsa.equilibrium(model, 0.0, preset_rad, vsa.gravity_torque(load, link, mass_hung))
    th1 = (model.harmonic_ratio + 1.0) * link - model.harmonic_ratio * eq.c_rad
    th2 = np.full_like(th1, preset_rad)
    return _plan(model, th1, th2, eq.motor_torques_nm, dt_s)


def clamp_plan(model: vsa.VsaParams, preset_rad: float, torque_from_nm: float,
               torque_to_nm: float, duration_s: float, dt_s: float) -> Plan:
    """Output clamped at q = 0: motor 1 winds the springs so that the clamp's torque (the
    actuator's output torque, N m) goes from `torque_from_nm` to `torque_to_nm` in
    `duration_s` (s), minimum jerk, at preset th2 (rad); the feed-forward is the holding
    torque, so the loop only corrects and damps the clamped rotor."""
    n = max(1, round(duration_s / dt_s))
    torque = torque_from_nm + (torque_to_nm - torque_from_nm) * minimum_jerk(
        np.arange(1, n + 1) / n)
    eq = vsa.equilibrium(model, 0.0, preset_rad, -torque)
    th1 = -model.harmonic_ratio * eq.c_rad
    th2 = np.full_like(th1, preset_rad)
    return _plan(model, th1, th2, eq.motor_torques_nm, dt_s)


def sweep_plan(model: vsa.VsaParams, load: vsa.LinkLoad, preset_rad: float,
               torque_amplitude_nm: float, motor_pace_rad_s: float, link_pace_rad_s: float,
               dt_s: float, points: int = 400) -> Plan:
    """Quasi-static torque cycle 0 -> +A -> 0 -> -A -> 0 (A in N m, load torque on the link)
    at preset th2 = `preset_rad` with the test mass hung (see the module docstring).

    motor_pace_rad_s, link_pace_rad_s: mean speeds (rad/s) of motor 1's link-equivalent
    angle and of the link that each leg keeps to; dt_s: cycle period (s).
    """
    moment = load.gravity_moment_nm()
    if not 0.0 < torque_amplitude_nm < moment:
        raise ValueError(f"torque amplitude {torque_amplitude_nm} N m must be below the "
                         f"test load's {moment:.4g} N m")
    legs = []
    for start, end in ((0.0, 1.0), (1.0, 0.0), (0.0, -1.0), (-1.0, 0.0)):
        tau = torque_amplitude_nm * np.linspace(start, end, points)
        link = np.arcsin(-tau / moment)
        eq = vsa.equilibrium(model, 0.0, preset_rad, tau)
        th1 = (model.harmonic_ratio + 1.0) * link - model.harmonic_ratio * eq.c_rad
        step = np.hypot(np.diff(th1) / ((model.harmonic_ratio + 1.0) * motor_pace_rad_s),
                        np.diff(link) / link_pace_rad_s)
        arc = np.concatenate([[0.0], np.cumsum(step)])
        n = max(1, round(MIN_JERK_PEAK * arc[-1] / dt_s))
        at = arc[-1] * minimum_jerk(np.arange(1, n + 1) / n)
        legs.append((np.interp(at, arc, th1), np.interp(at, arc, eq.motor_torques_nm[0]),
                     np.interp(at, arc, eq.motor_torques_nm[1])))
    th1, hold1, hold2 = (np.concatenate(parts) for parts in zip(*legs, strict=True))
    th2 = np.full_like(th1, preset_rad)
    return _plan(model, th1, th2, (hold1, hold2), dt_s)


def largest_preset(model: vsa.VsaParams, iterations: int = 50) -> float:
    """Largest preset th2 (rad) with an unloaded equilibrium within the springs' travel."""
    low = 0.0
    high = (2.0 * model.harmonic_ratio + 1.0) * min(model.spring1.travel_rad,
                                                    model.spring2.travel_rad)
    for _ in range(iterations):
        middle = 0.5 * (low + high)
        try:
            vsa.equilibrium(model, 0.0, middle)
        except ValueError:
            high = middle
        else:
            low = middle
    return low


class Compensation:
    """th1 (rad) that holds the unloaded link at 0 rad for any preset th2 (rad): exact eq. 21
    (motor1_for_link) tabulated once over the presets the springs allow, for the real-time
    loop."""

    def __init__(self, model: vsa.VsaParams, samples: int = 4001) -> None:
        top = largest_preset(model)
        self._th2 = np.linspace(-top, top, samples)
        self._th1 = vsa.motor1_for_link(model, 0.0, self._th2)

    def th1_rad(self, th2_rad: float) -> float:
        """Motor 1 angle (rad, after the stage) holding the link at 0 at preset th2 (rad)."""
        return float(np.interp(th2_rad, self._th2, self._th1))
