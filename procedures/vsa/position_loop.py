"""The bench's outer position loop: one PID per motor, run on the master every cycle (1 kHz).

The drives run in CST; every cycle the master reads each motor-shaft angle (TPDO), computes
a torque with the PID and sends it as the drive's target torque (RPDO), as the paper's cRIO
did (Sec. V-A). Design, per motor, on the nominal motor-shaft inertia J (kg m^2), plant
1 / (J s^2):

    C(s) = kp + ki / s + kd s / (tf s + 1)

shaped as a lead (derivative zero at wc / lead_ratio, filter pole at wc lead_ratio) around the
crossover wc = 2 pi bandwidth_hz, with the integral corner at wc / integral_ratio, and the gain
chosen so that the discrete loop (controller by Tustin, plant by zero-order hold, both with
python-control's c2d) crosses 0 dB at wc. With the defaults (70 Hz, lead ratio 5, integral
ratio 10) the phase margin is about 49 deg and the gain margin about 13 dB at the nominal
inertia (`PidDesign.phase_margin_deg`, `gain_margin_db`); the closed loop stays stable with
the inertia between half and three times nominal (phase margin above 35 deg), which covers
the link's inertia seen through soft or stiff springs. 70 Hz is about the highest crossover
the 1 kHz sampling allows with that margin (zero-order hold and Tustin filter lag 20 deg
there); the stiffer the loop, the better motor 2 holds its preset while the springs' load
changes. The integral makes the static stiffness infinite, so a held motor does not drift
under a spring preload.

Runtime form (per cycle, error e = reference - measured, rad): the Tustin integrator
i += ki T / 2 (e + e_prev), held while the output saturates against the same sign (anti-windup);
the filtered derivative d = a d + b (e - e_prev); torque = kp e + i + d + feed-forward,
clipped to the drive's torque limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import control


@dataclass(frozen=True)
class PidDesign:
    """A designed and discretised PID (SI: N m/rad, N m/(rad s), N m s/rad, s)."""

    inertia_kg_m2: float
    cycle_period_s: float
    bandwidth_hz: float
    kp: float
    ki: float
    kd: float
    filter_time_constant_s: float
    phase_margin_deg: float
    gain_margin_db: float
    integral_gain: float
    """Tustin integrator coefficient ki T / 2 (N m/rad)."""
    derivative_pole: float
    """Discrete pole a of the filtered derivative."""
    derivative_gain: float
    """Discrete gain b of the filtered derivative (N m/rad)."""

    def controller(self) -> control.TransferFunction:
        """The discrete controller C(z) (N m per rad of error)."""
        import control

        return control.c2d(_continuous(self.kp, self.ki, self.kd, self.filter_time_constant_s),
                           self.cycle_period_s, method="tustin")

    def loop(self, inertia_kg_m2: float | None = None) -> control.TransferFunction:
        """Discrete open loop C(z) P(z) with the plant 1 / (J s^2) (nominal J by default)."""
        import control

        plant = control.tf([1.0], [inertia_kg_m2 or self.inertia_kg_m2, 0.0, 0.0])
        return self.controller() * control.c2d(plant, self.cycle_period_s, method="zoh")


def _continuous(kp: float, ki: float, kd: float, tf_s: float) -> control.TransferFunction:
    """kp + ki / s + kd s / (tf s + 1)."""
    import control

    return (control.tf([kp], [1.0]) + control.tf([ki], [1.0, 0.0])
            + control.tf([kd, 0.0], [tf_s, 1.0]))


def design_pid(inertia_kg_m2: float, cycle_period_s: float, bandwidth_hz: float = 70.0,
               lead_ratio: float = 5.0, integral_ratio: float = 10.0) -> PidDesign:
    """PID for the motor-shaft inertia `inertia_kg_m2` (kg m^2) at `cycle_period_s` (s).

    bandwidth_hz: crossover frequency (Hz); lead_ratio: crossover over the derivative zero
    (and filter pole over the crossover); integral_ratio: crossover over the integral corner.
    python-control is imported here, at the first design, not with the procedure.
    """
    import control

    wc = 2.0 * math.pi * bandwidth_hz
    wd, wf, wi = wc / lead_ratio, wc * lead_ratio, wc / integral_ratio
    tf_s = 1.0 / wf
    # series form K (1 + wi / s)(s / wd + 1) / (s / wf + 1) in parallel terms, for K = 1
    ki1 = wi
    kp1 = (wi + wd) / wd - ki1 * tf_s
    kd1 = 1.0 / wd - kp1 * tf_s
    plant = control.c2d(control.tf([1.0], [inertia_kg_m2, 0.0, 0.0]), cycle_period_s, "zoh")
    unit = control.c2d(_continuous(kp1, ki1, kd1, tf_s), cycle_period_s, "tustin") * plant
    gain = 1.0 / abs(complex(unit(np.exp(1j * wc * cycle_period_s))))
    kp, ki, kd = gain * kp1, gain * ki1, gain * kd1
    derivative = control.c2d(control.tf([kd, 0.0], [tf_s, 1.0]), cycle_period_s, "tustin")
    num, den = (np.ravel(v) for v in control.tfdata(derivative))
    integrator = control.c2d(control.tf([ki], [1.0, 0.0]), cycle_period_s, "tustin")
    i_num, _ = (np.ravel(v) for v in control.tfdata(integrator))
    gm, pm, _, _ = control.margin(gain * unit)
    return PidDesign(
        inertia_kg_m2=inertia_kg_m2, cycle_period_s=cycle_period_s, bandwidth_hz=bandwidth_hz,
        kp=kp, ki=ki, kd=kd, filter_time_constant_s=tf_s, phase_margin_deg=float(pm),
        gain_margin_db=20.0 * math.log10(gm) if math.isfinite(gm) else math.inf,
        integral_gain=float(i_num[0]),
        derivative_pole=float(-den[1] / den[0]), derivative_gain=float(num[0] / den[0]))


class PositionPid:
    """One motor's PID at run time (see the module docstring); plain floats, one call a cycle."""

    def __init__(self, design: PidDesign, torque_limit_nm: float) -> None:
        self.design = design
        self.torque_limit_nm = torque_limit_nm
        self._kp = design.kp
        self._ki = design.integral_gain
        self._a = design.derivative_pole
        self._b = design.derivative_gain
        self._integral_nm = 0.0
        self._derivative_nm = 0.0
        self._error_rad = 0.0

    def reset(self, integral_nm: float = 0.0) -> None:
        """Start afresh (zero error history), the integrator at `integral_nm` (N m)."""
        self._integral_nm = integral_nm
        self._derivative_nm = 0.0
        self._error_rad = 0.0

    def torque_nm(self, error_rad: float, feedforward_nm: float = 0.0) -> float:
        """Torque command (N m) for this cycle's position error (rad), limited."""
        previous = self._error_rad
        self._error_rad = error_rad
        self._derivative_nm = self._a * self._derivative_nm + self._b * (error_rad - previous)
        integral = self._integral_nm + self._ki * (error_rad + previous)
        limit = self.torque_limit_nm
        demand = self._kp * error_rad + integral + self._derivative_nm + feedforward_nm
        if -limit < demand < limit or (demand >= limit) != (error_rad > 0.0):
            self._integral_nm = integral
        return min(max(demand, -limit), limit)
