"""Simulated VSA-HD (Plant protocol): two motors, two harmonic drives, two springs, the link.

Axes: "motor1", "motor2", the motor shafts before the 1.6:1 first stage (the drives see
motor-shaft angles). Generalised coordinates x = (q, c, f2): link, joined circular splines,
HD2's dynamic spline. Ideal harmonic drives make the motor angles linear in x (Willis formula,
models.vsa): th1 = (N + 1) q - N c, th2 = (N + 1) f2 - N c, shaft = stage x th. So the
mass matrix is constant,

    M = J1' a1 a1^T + J2' a2 a2^T + diag(J_link, J_c, J_f2),   J_i' = stage^2 J_rotor_i,
    a1 = (N + 1, -N, 0),  a2 = (0, -N, N + 1),

and the small node inertias ride on the reflected rotor inertias: three degrees of freedom,
no fast internal mode. Generalised forces: motor shaft torques stage x tau_i along a_i (each
within its amplifier and voltage limits, less friction: models.vsa.motor_shaft_torque),
-tau_s1(c) and -tau_s2(f2) from the springs (tabulated: sim.plants.vsa.spring_table), gravity of
bar and test mass and the link damping on q.

Integration: velocity Verlet (kick, drift, kick) with the position forces at both ends of the
step and the velocity forces from its start. The scheme is symplectic, so the free plant with
no friction or damping keeps its energy; it is stable while omega dt < 2 for the stiffest
mode (the bar alone on the springs near their rated torque: ~1e4 rad/s).

Holding the link: the output clamp and the hard stops hold q by a constraint (row and column 0
of M^-1 zeroed; the reaction follows from row 0 of M a = Q + lambda e0). Engaging it is an
inelastic impact that keeps the momentum of c and f2. A stop lets go when its reaction would
pull; the clamp when released.

Fixtures (`operator_action`): "clamp_output", "release_output", "hang_mass", "unhang_mass".
Clamp with the bar hanging (q = 0) unless the reading should include gravity. Sensors
(`read_sensor`): "output_angle_rad" and "output_encoder_counts" (the output encoder),
"link_torque_nm" (the clamp's torque sensor: the torque the link puts on the clamp, 0 when
released). Limits (PlantLimitError, on the step a limit is first crossed): the link strikes a
hard stop, a spring goes beyond its rated torque. Faults (`inject_fault`, for the fault
campaign): "break_spring:1" / "break_spring:2" - the spring element breaks and carries no
torque from then on; as for a spring beyond its rating, the plant reports it as a
PlantLimitError with the next step (a fault of every drive).
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable, Sequence
from dataclasses import asdict, is_dataclass, replace
from functools import cached_property

import numpy as np

from models import vsa
from models.springs import SpringElement
from sim.plant import PlantLimitError
from sim.plants.vsa.params import VsaPlantParams
from sim.plants.vsa.sensors import OutputEncoder, TorqueSensor
from sim.plants.vsa.spring_table import SpringTable

AXES = ("motor1", "motor2")

Vec3 = tuple[float, float, float]


def _spring_parameters(spring: SpringElement) -> dict[str, object]:
    """The parameters of a spring element, which is a dataclass (models.springs)."""
    if not is_dataclass(spring) or isinstance(spring, type):
        raise TypeError(f"spring element {spring!r} is not a dataclass instance")
    return asdict(spring)


class _BrokenSpring:
    """A spring element that broke: no torque, no rating to exceed."""

    low_rad = -math.inf
    high_rad = math.inf

    def torque(self, _q: float) -> float:
        return 0.0


class VsaPlant:
    """Simulated VSA-HD (SI units); implements the Plant and FaultablePlant protocols."""

    axes = AXES
    plant_faults = ("break_spring:1", "break_spring:2")

    def __init__(self, params: VsaPlantParams | None = None,
                 drive_torque_limits_nm: tuple[float, float] = (math.inf, math.inf)) -> None:
        self.params = params or VsaPlantParams()
        self.model = self.params.to_model()
        self.drive_torque_limits_nm = drive_torque_limits_nm
        """The torque limits (N m) the drives of motor 1 and motor 2 apply to their commands
        (0x6072): with the amplifier limits, what bounds maximum activation in the truth."""
        self.load = self.params.link.to_load()
        self.time_s = 0.0
        self._n = self.model.harmonic_ratio
        self._g = self.model.stage_ratio
        self._motor1, self._motor2 = self.model.motor1, self.model.motor2
        self._motor_laws = (vsa.motor_torque_law(self._motor1), vsa.motor_torque_law(self._motor2))
        limit = self.params.spring_torque_limit_nm
        spring1 = SpringTable(self.model.spring1, limit)
        self._spring1: SpringTable | _BrokenSpring = spring1
        self._spring2: SpringTable | _BrokenSpring = (
            spring1 if self.model.spring2 == self.model.spring1
            else SpringTable(self.model.spring2, limit))
        self._broken: str | None = None
        self._damping = self.model.link_damping_nm_s_per_rad
        self._stop_rad = self.params.link.stop_rad
        rng = random.Random(self.params.seed)
        self._encoder = OutputEncoder(self.params.output_encoder, rng)
        self._torque_sensor = TorqueSensor(self.params.torque_sensor, rng)
        self._x: Vec3 = (0.0, 0.0, 0.0)
        self._v: Vec3 = (0.0, 0.0, 0.0)
        self._clamped = False
        self._stop_side = 0  # +1 / -1 while the link rests on a hard stop
        self._held = False  # clamped or on a stop
        self._over = (False, False)  # S1, S2 beyond their rating
        self._velocity_forces = (0.0, 0.0, 0.0)  # on (q, c, f2) in the last step (N m)
        self._mass_hung = self.params.link.test_mass_hung
        self._inertia_changed()
        self._sensors: dict[str, Callable[[], float]] = {
            "output_angle_rad": lambda: self._encoder.angle_rad(self._x[0]),
            "output_encoder_counts": lambda: float(self._encoder.counts(self._x[0])),
            "link_torque_nm": lambda: self._torque_sensor.read(self.clamp_torque_nm()),
        }

    # --- Plant protocol -------------------------------------------------------------------

    def axis_position_rad(self, axis: int) -> float:
        """Motor-shaft angle of `axis` (rad)."""
        q, c, f2 = self._x
        node = q if axis == 0 else f2
        return self._g * ((self._n + 1.0) * node - self._n * c)

    def axis_velocity_rad_s(self, axis: int) -> float:
        """Motor-shaft speed of `axis` (rad/s)."""
        q, c, f2 = self._v
        node = q if axis == 0 else f2
        return self._g * ((self._n + 1.0) * node - self._n * c)

    def step(self, dt_s: float, torques_nm: Sequence[float]) -> None:
        """Advance by `dt_s` (s) under the motor torque commands (N m).

        Raises PlantLimitError on the step the link strikes a stop or a spring its rating.
        """
        self.advance(dt_s, ((torques_nm[0],), (torques_nm[1],)))

    def advance(self, dt_s: float, torque_steps_nm: Sequence[Sequence[float]]) -> None:
        """Substeps of `dt_s` (s) under motor torque commands torque_steps_nm[axis][k] (N m).

        Velocity Verlet per substep (the position forces at the new positions, the velocity
        forces at the old speeds), the state kept in locals between substeps and written back
        before anything that reads it (a stop, a spring's rating, a broken spring) and at the
        end: the same arithmetic as one substep at a time, at a fraction of the calls.
        """
        n, g = self._n, self._g
        n1 = n + 1.0
        torque1_of, torque2_of = self._motor_laws
        damping, stop, half = self._damping, self._stop_rad, 0.5 * dt_s
        gravity = self.load.gravity_moment_nm(self._mass_hung)
        spring1, spring2 = self._spring1, self._spring2
        torque1_at, torque2_at = spring1.torque, spring2.torque
        low1, high1, low2, high2 = spring1.low_rad, spring1.high_rad, spring2.low_rad, \
            spring2.high_rad
        m = self._minv
        q, c, f2 = self._x
        vq, vc, vf = self._v
        pq, pc, pf = self._position_acceleration
        fq = fc = ff = position_q = 0.0
        for command1, command2 in zip(*torque_steps_nm, strict=True):
            t1 = g * torque1_of(command1, g * (n1 * vq - n * vc))
            t2 = g * torque2_of(command2, g * (n1 * vf - n * vc))
            fq, fc, ff = n1 * t1 - damping * vq, -n * (t1 + t2), n1 * t2
            aq = m[0] * fq + m[1] * fc + m[2] * ff
            ac = m[3] * fq + m[4] * fc + m[5] * ff
            af = m[6] * fq + m[7] * fc + m[8] * ff
            vq += half * (pq + aq)
            vc += half * (pc + ac)
            vf += half * (pf + af)
            q, c, f2 = q + dt_s * vq, c + dt_s * vc, f2 + dt_s * vf
            self.time_s += dt_s
            if not self._held and (q > stop or q < -stop):
                self._strike_stop(q, c, f2, (vq, vc, vf))
            position_q, position_c, position_f = -gravity * math.sin(q), -torque1_at(c), \
                -torque2_at(f2)
            pq = m[0] * position_q + m[1] * position_c + m[2] * position_f
            pc = m[3] * position_q + m[4] * position_c + m[5] * position_f
            pf = m[6] * position_q + m[7] * position_c + m[8] * position_f
            vq, vc, vf = vq + half * (pq + aq), vc + half * (pc + ac), vf + half * (pf + af)
            if self._stop_side or not (low1 <= c <= high1 and low2 <= f2 <= high2) \
                    or self._over != (False, False) or self._broken is not None:
                self._store((q, c, f2), (vq, vc, vf), position_q, (pq, pc, pf), (fq, fc, ff))
                self._leave_stop_or_check_springs()
                m = self._minv
                pq, pc, pf = self._position_acceleration
        self._store((q, c, f2), (vq, vc, vf), position_q, (pq, pc, pf), (fq, fc, ff))

    def _store(self, x: Vec3, v: Vec3, position_force_q: float, position_acceleration: Vec3,
               velocity_forces: Vec3) -> None:
        """Write back the state `advance` keeps in locals."""
        self._x, self._v, self._velocity_forces = x, v, velocity_forces
        self._position_force_q, self._position_acceleration = (position_force_q,
                                                               position_acceleration)

    def _leave_stop_or_check_springs(self) -> None:
        """After a substep off the nominal path: leave a stop the link pulls away from, raise
        PlantLimitError for a spring beyond its rating or broken."""
        if self._stop_side and self._stop_side * self._reaction_nm() < 0.0:
            self._stop_side = 0
            self._select_inverse()
        self._check_springs()
        if self._broken is not None:
            broken, self._broken = self._broken, None
            raise PlantLimitError(f"spring {broken} broke")

    def inject_fault(self, name: str) -> None:
        """"break_spring:1" or "break_spring:2" (see the module docstring)."""
        if name not in self.plant_faults:
            raise ValueError(f"VSA-HD plant: unknown fault {name!r}")
        if name.endswith("1"):
            self._spring1 = _BrokenSpring()
        else:
            self._spring2 = _BrokenSpring()
        self._broken = "S" + name[-1]

    @property
    def sensor_names(self) -> tuple[str, ...]:
        """The sensors of the module docstring."""
        return tuple(self._sensors)

    def axis_inertia_kg_m2(self, axis: int) -> float:
        """The rotor inertia of motor 1 or 2 (kg m^2), what its drive is tuned for."""
        motor = self.params.motor1 if axis == 0 else self.params.motor2
        return motor.rotor_inertia_kg_m2

    def read_sensor(self, name: str) -> float:
        """Value of sensor `name` (see the module docstring), SI."""
        try:
            read = self._sensors[name]
        except KeyError:
            raise KeyError(f"VSA-HD plant has no sensor {name!r}") from None
        return read()

    def operator_action(self, action: str) -> str:
        """Carry out a fixture prompt (see the module docstring); return what was done."""
        if action in ("clamp_output", "release_output"):
            self._clamped = action == "clamp_output"
            if self._clamped:
                self._hold_link()
            self._select_inverse()
            state = "clamped" if self._clamped else "released"
            return f"output {state} at {self._x[0]:+.4f} rad"
        if action in ("hang_mass", "unhang_mass"):
            self._mass_hung = action == "hang_mass"
            self._inertia_changed()
            state = "hung on" if self._mass_hung else "taken off"
            return f"{self.load.test_mass_kg:g} kg test mass {state} the bar"
        raise ValueError(f"VSA-HD plant: unknown operator action {action!r}")

    def truth(self) -> dict[str, object]:
        """Table I figures by measurement name (SI), spring parameters and the fixture state."""
        model = self.model
        return {
            **self.datasheet.figures(),
            "units": dict(vsa.DATASHEET_UNITS),
            "preset_max_rad": model.preset_max_rad,
            "spring_kind": self.params.spring_kind,
            "spring": _spring_parameters(model.spring1),
            "spring_travel_rad": model.spring1.travel_rad,
            "harmonic_ratio": model.harmonic_ratio,
            "stage_ratio": model.stage_ratio,
            "gravity_moment_nm": self.load.gravity_moment_nm(self._mass_hung),
            "output_encoder_rad_per_count": self._encoder.rad_per_count,
            "link_rad": self._x[0],
            "clamped": self._clamped,
            "mass_hung": self._mass_hung,
        }

    # --- truth helpers and state ----------------------------------------------------------

    @cached_property
    def datasheet(self) -> vsa.Datasheet:
        """Table I of the true parameters within every limit of the simulated hardware: the
        motors' amplifier and drive torque limits, the springs' rating (computed once)."""
        model, (drive1, drive2) = self.model, self.drive_torque_limits_nm
        limited = replace(
            model,
            motor1=replace(model.motor1, max_torque_nm=min(model.motor1.max_torque_nm, drive1)),
            motor2=replace(model.motor2, max_torque_nm=min(model.motor2.max_torque_nm, drive2)))
        return vsa.datasheet(limited, self.params.spring_torque_limit_nm)

    def true_stiffness_nm_per_rad(self, preset_rad: float, load_torque_nm: float = 0.0) -> float:
        """True link stiffness (N m/rad) at preset th2 (rad) under a link load torque (N m)."""
        return float(vsa.stiffness_at(self.model, preset_rad, load_torque_nm))

    def clamp_torque_nm(self) -> float:
        """True torque the link puts on the clamp (N m); 0 when released."""
        return self._reaction_nm() if self._clamped else 0.0

    def mechanical_energy_j(self) -> float:
        """Kinetic energy, spring energy (model) and gravity (J)."""
        q, c, f2 = self._x
        v = np.array(self._v)
        kinetic = 0.5 * float(v @ self._mass @ v)
        springs = float(self.model.spring1.energy(c) + self.model.spring2.energy(f2))
        gravity = self.load.gravity_moment_nm(self._mass_hung) * (1.0 - math.cos(q))
        return kinetic + springs + gravity

    def link_inertia_kg_m2(self) -> float:
        """Hub, bar about its end and (when hung) the test mass as a point (kg m^2)."""
        link = self.params.link
        inertia = link.hub_inertia_kg_m2 + link.bar_mass_kg * link.bar_length_m**2 / 3.0
        if self._mass_hung:
            inertia += link.test_mass_kg * link.mass_arm_m**2
        return inertia

    def set_state(self, positions_rad: Vec3, velocities_rad_s: Vec3 = (0.0, 0.0, 0.0)) -> None:
        """Place the plant at (q, c, f2) (rad) moving at their rates (rad/s); tests, set-up.

        Off any hard stop; a clamped link keeps still.
        """
        q, c, f2 = (float(p) for p in positions_rad)
        vq, vc, vf = (float(v) for v in velocities_rad_s)
        self._x, self._v = (q, c, f2), (0.0 if self._clamped else vq, vc, vf)
        self._stop_side = 0
        self._select_inverse()
        self._over = self._spring_flags()

    @property
    def state(self) -> tuple[Vec3, Vec3]:
        """((q, c, f2) (rad), their rates (rad/s))."""
        return self._x, self._v

    # --- internals ------------------------------------------------------------------------

    def _inertia_changed(self) -> None:
        """Rebuild M, both inverses and the impact projection after a change of the load."""
        n, g = self._n, self._g
        a1 = np.array([n + 1.0, -n, 0.0])
        a2 = np.array([0.0, -n, n + 1.0])
        self._mass = (g * g * self._motor1.rotor_inertia_kg_m2 * np.outer(a1, a1)
                      + g * g * self._motor2.rotor_inertia_kg_m2 * np.outer(a2, a2)
                      + np.diag([self.link_inertia_kg_m2(), self.params.c_node_inertia_kg_m2,
                                 self.params.f2_node_inertia_kg_m2]))
        held = np.zeros((3, 3))
        held[1:, 1:] = np.linalg.inv(self._mass[1:, 1:])
        self._inverses = (tuple(np.linalg.inv(self._mass).ravel().tolist()),
                          tuple(held.ravel().tolist()))
        self._mass_q = tuple(self._mass[0].tolist())
        self._impact = tuple(np.linalg.solve(self._mass[1:, 1:], self._mass[1:, 0]).tolist())
        self._select_inverse()

    def _select_inverse(self) -> None:
        """Use the held or the free M^-1 and refresh the position forces."""
        self._held = self._clamped or self._stop_side != 0
        self._minv = self._inverses[self._held]
        self._update_position_forces()

    def _hold_link(self) -> None:
        """Stop the link inelastically: c and f2 keep their momentum, q-dot becomes 0."""
        vq, vc, vf = self._v
        kc, kf = self._impact
        self._v = (0.0, vc + kc * vq, vf + kf * vq)

    def _strike_stop(self, q: float, c: float, f2: float, velocity: Vec3) -> None:
        """The link reached a hard stop during this step: hold it there and raise."""
        side = 1 if q > 0.0 else -1
        self._x, self._v = (side * self._stop_rad, c, f2), velocity
        self._stop_side = side
        self._hold_link()
        self._select_inverse()
        raise PlantLimitError(f"link hit its hard stop at {q:+.3f} rad "
                              f"(stops at +/-{self._stop_rad:.3f} rad)")

    def _reaction_nm(self) -> float:
        """Torque the held link puts on what holds it (N m): Q_q - M_qc a_c - M_qf a_f."""
        _, pc, pf = self._position_acceleration
        fq, fc, ff = self._velocity_forces
        m = self._minv
        ac = m[3] * fq + m[4] * fc + m[5] * ff
        af = m[6] * fq + m[7] * fc + m[8] * ff
        _, m_qc, m_qf = self._mass_q
        return fq + self._position_force_q - m_qc * (pc + ac) - m_qf * (pf + af)

    def _update_position_forces(self) -> Vec3:
        """Position forces at the current x; caches and returns M^-1 times them (rad/s^2)."""
        q, c, f2 = self._x
        fq = -self.load.gravity_moment_nm(self._mass_hung) * math.sin(q)
        fc = -self._spring1.torque(c)
        ff = -self._spring2.torque(f2)
        m = self._minv
        self._position_force_q = fq
        self._position_acceleration = (m[0] * fq + m[1] * fc + m[2] * ff,
                                       m[3] * fq + m[4] * fc + m[5] * ff,
                                       m[6] * fq + m[7] * fc + m[8] * ff)
        return self._position_acceleration

    def _spring_flags(self) -> tuple[bool, bool]:
        """(S1 beyond its rating, S2 beyond its rating)."""
        _, c, f2 = self._x
        s1, s2 = self._spring1, self._spring2
        return not s1.low_rad <= c <= s1.high_rad, not s2.low_rad <= f2 <= s2.high_rad

    def _check_springs(self) -> None:
        """Raise PlantLimitError on the step a spring first goes beyond its rating."""
        flags = self._spring_flags()
        if flags == self._over:
            return
        new = [now and not before for now, before in zip(flags, self._over, strict=True)]
        self._over = flags
        limit = self.params.spring_torque_limit_nm
        for name, angle, hit in (("S1", self._x[1], new[0]), ("S2", self._x[2], new[1])):
            if hit:
                raise PlantLimitError(f"spring {name} over-extended at {angle:+.4f} rad "
                                      f"(torque above its {limit:g} N m rating)")
