"""Plant of the elastic mobile cable robot bench: six slider axes, three elastic cables, a mass.

Axes (drive order): slider11, slider12, slider21, slider22, slider31, slider32; side i has
slider i1 (cable anchor, node 2i-1) and slider i2 (pulley, node 2i). Cable tensions come from
`models.cable_robot` with the TRUE parameters. The cable pulls slider i1 towards the idler
with its tension f and slider i2 with f (1 + u . t) along the rail (u: pulley direction seen
from the end-effector, t: rail direction), which is minus the gradient of the spring energy.

Sensors (`read_sensor`): "cable_force_n" (the in-line sensor, when mounted), "ee_x_m" and
"ee_y_m" (for the simulated tracker only), "slack_cable_count", and "<axis>_home_switch"
(1.0 while the slider is on the idler side of its rail's home switch, else 0.0).
Operator actions: "clamp_end_effector", "release_end_effector", "mount_force_sensor:<cable 1-3>",
"unmount_force_sensor", "apply_force:<fx_n>,<fy_n>" (a known force on the end-effector, as a
weight hung over a pulley; it stays until the next apply_force or "remove_force") and
"remove_force". At every apply_force of a non-zero force on a new slider configuration the
true stiffness there is noted for `truth()["stiffness_checks"]`.
Limits (PlantLimitError, raised once when the limit is crossed, after the step is complete):
a spring extended beyond its maximum, a carriage driven into a hard stop above the force limit.
Faults (`inject_fault`, for the fault campaign): "break_cable:1" .. "break_cable:3" - the
cable breaks and carries no tension from then on; the plant reports it as a PlantLimitError
with the next step (a fault of every drive).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace
from functools import partial
from typing import TypedDict

import numpy as np

from models import cable_point
from models import cable_robot as model
from sim.plant import PlantLimitError
from sim.plants.cable.caster import CasterMass
from sim.plants.cable.disturbance import DisturbanceForce
from sim.plants.cable.force_sensor import InlineForceSensor
from sim.plants.cable.params import CablePlantParams
from sim.plants.cable.slider import ScrewSlider

AXES = ("slider11", "slider12", "slider21", "slider22", "slider31", "slider32")
NEGATIVE_END_ERROR = 0x8A80  # EPOS4 "negative limit switch error": crash at the idler end
POSITIVE_END_ERROR = 0x8A81  # EPOS4 "positive limit switch error": crash at the far end


class StiffnessCheck(TypedDict):
    """The true stiffness noted at an apply_force on a new slider configuration."""

    slider_positions_mm: dict[str, float]
    stiffness_matrix_n_per_mm: list[list[float]]
    eigenvalues_n_per_mm: list[float]


def _switch_active(slider: ScrewSlider, switch_m: float) -> float:
    """A rail's home switch: 1.0 on the idler side of `switch_m` (m), else 0.0."""
    return float(slider.position_m < switch_m)


def split_sliders(positions_m: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """Six slider positions in axis order (m) -> (l1, l2), each (3,) (m)."""
    p = np.asarray(positions_m, dtype=float)
    return p[0::2].copy(), p[1::2].copy()


class CablePlant:
    """Simulated elastic mobile cable robot (SI units); implements the Plant and
    FaultablePlant protocols."""

    axes = AXES
    plant_faults = ("break_cable:1", "break_cable:2", "break_cable:3")

    def __init__(self, params: CablePlantParams | None = None) -> None:
        self.params = params or CablePlantParams()
        self.robot = self.params.robot.to_model()
        self.time_s = 0.0
        slider = self.params.slider
        self._sliders = tuple(ScrewSlider(slider, pos, zero) for pos, zero in
                              zip(self.params.initial_slider_positions_m, slider.shaft_zero_m,
                                  strict=True))
        self._l1, self._l2 = split_sliders(self.params.initial_slider_positions_m)
        initial_m = self.params.initial_ee_position_m
        self._x = np.array(
            model.forward_kinetostatics(self.robot, self._l1, self._l2, np.zeros(2))
            if initial_m is None else initial_m, dtype=float)
        self._ee = CasterMass(self.params.end_effector, float(self._x[0]), float(self._x[1]))
        disturbance_seed, sensor_seed = np.random.SeedSequence(self.params.seed).spawn(2)
        self._disturbance = DisturbanceForce(self.params.disturbance,
                                             int(disturbance_seed.generate_state(1)[0]))
        self._force_sensor = InlineForceSensor(self.params.force_sensor,
                                               int(sensor_seed.generate_state(1)[0]))
        self._rails = model.rail_directions(self.robot).tolist()
        self._max_tension_n = [k * self.robot.max_spring_extension_m
                               for k in self.robot.spring_rate_n_per_m]
        self._applied_n = (0.0, 0.0)
        self._stiffness_checks: list[StiffnessCheck] = []
        self._over_extended = [False] * 3
        self._crashed = [False] * 6
        self._listeners: list[Callable[[], None]] = []
        self._broken: str | None = None
        self._sensors: dict[str, Callable[[], float]] = {
            "cable_force_n": lambda: self._force_sensor.read(self._tensions_now()),
            "ee_x_m": lambda: self._ee.x_m,
            "ee_y_m": lambda: self._ee.y_m,
            "slack_cable_count": lambda: float(sum(f <= 0.0 for f in self._tensions_now())),
        }
        for screw, axis, switch_m in zip(self._sliders, AXES, self.params.home_switches_m,
                                         strict=True):
            self._sensors[f"{axis}_home_switch"] = partial(_switch_active, screw, switch_m)

    # --- Plant protocol -------------------------------------------------------------------

    def axis_position_rad(self, axis: int) -> float:
        """Motor-shaft angle of `axis` (rad)."""
        s = self._sliders[axis]
        return (s.position_m - s.shaft_zero_m) * s.rad_per_m

    def axis_velocity_rad_s(self, axis: int) -> float:
        """Motor-shaft speed of `axis` (rad/s)."""
        s = self._sliders[axis]
        return s.velocity_m_s * s.rad_per_m

    def step(self, dt_s: float, torques_nm: Sequence[float]) -> None:
        """Advance by `dt_s` (s) under the six motor torques (N m); may raise PlantLimitError."""
        tensions, pulling = self._cable_state()
        ux, uy = pulling
        sliders = self._sliders
        rails = self._rails
        fx, fy = self._disturbance.step(dt_s)
        fx += self._applied_n[0]
        fy += self._applied_n[1]
        for i in range(3):
            f = tensions[i]
            fx += ux[i] * f
            fy += uy[i] * f
            tx, ty = rails[i]
            sliders[2 * i].step(dt_s, torques_nm[2 * i], -f)
            sliders[2 * i + 1].step(dt_s, torques_nm[2 * i + 1],
                                    -f * (1.0 + ux[i] * tx + uy[i] * ty))
        self._ee.step(dt_s, fx, fy)
        self.time_s += dt_s
        for listener in self._listeners:
            listener()
        self._check_limits(tensions)
        if self._broken is not None:
            broken, self._broken = self._broken, None
            raise PlantLimitError(f"cable {broken} broke")

    def inject_fault(self, name: str) -> None:
        """"break_cable:1" .. "break_cable:3" (see the module docstring)."""
        if name not in self.plant_faults:
            raise ValueError(f"cable plant: unknown fault {name!r}")
        cable = int(name[-1]) - 1
        rates = list(self.robot.spring_rate_n_per_m)
        rates[cable] = 0.0
        self.robot = replace(self.robot, spring_rate_n_per_m=(rates[0], rates[1], rates[2]))
        self._max_tension_n[cable] = 0.0
        self._broken = name[-1]

    @property
    def sensor_names(self) -> tuple[str, ...]:
        """The sensors of the module docstring."""
        return tuple(self._sensors)

    def axis_inertia_kg_m2(self, axis: int) -> float:
        """Motor, coupling and screw inertia at the motor shaft of slider `axis` (kg m^2)."""
        return self._sliders[axis].shaft_inertia_kg_m2

    def read_sensor(self, name: str) -> float:
        """Value of sensor `name` (see the module docstring), SI."""
        try:
            read = self._sensors[name]
        except KeyError:
            raise KeyError(f"cable plant has no sensor {name!r}") from None
        return read()

    def operator_action(self, action: str) -> str:
        """Carry out a fixture prompt (see the module docstring); return what was done."""
        name, _, argument = action.partition(":")
        if name == "clamp_end_effector" and not argument:
            self._ee.set_clamped(True)
            return (f"end-effector clamped at ({self._ee.x_m * 1e3:.1f}, "
                    f"{self._ee.y_m * 1e3:.1f}) mm")
        if name == "release_end_effector" and not argument:
            self._ee.set_clamped(False)
            return "end-effector released"
        if name == "mount_force_sensor" and argument in ("1", "2", "3"):
            self._force_sensor.cable = int(argument) - 1
            return f"force sensor mounted in cable {argument}"
        if name == "unmount_force_sensor" and not argument:
            self._force_sensor.cable = None
            return "force sensor removed"
        if name == "apply_force" and argument:
            return self._apply_force(action, argument)
        if name == "remove_force" and not argument:
            self._applied_n = (0.0, 0.0)
            return "applied force removed"
        raise ValueError(f"cable plant: unknown operator action {action!r}")

    def truth(self) -> dict[str, object]:
        """True robot parameters and state (mm and N/mm where a lab quotes them)."""
        r = self.robot
        l1, l2, x = self._configuration()
        stiffness = model.stiffness_matrix(r, l1, l2, x)
        return {
            "spring_rate_n_per_mm": [k * 1e-3 for k in r.spring_rate_n_per_m],
            "rest_length_mm": [length * 1e3 for length in r.rest_length_m],
            **{f"spring_rate_{i}": k * 1e-3
               for i, k in enumerate(r.spring_rate_n_per_m, start=1)},
            **{f"rest_length_{i}": length * 1e3
               for i, length in enumerate(r.rest_length_m, start=1)},
            "side_distance_mm": r.side_distance_m * 1e3,
            "vertex_offsets_mm": (np.asarray(r.vertex_offsets_m) * 1e3).tolist(),
            "vertices_mm": (model.vertices(r) * 1e3).tolist(),
            "max_spring_extension_mm": r.max_spring_extension_m * 1e3,
            "screw_lead_mm": self.params.slider.screw_lead_m * 1e3,
            "shaft_inertia_kg_m2": self._sliders[0].shaft_inertia_kg_m2,
            "slider_positions_mm": {a: s.position_m * 1e3
                                    for a, s in zip(AXES, self._sliders, strict=True)},
            "ee_position_mm": (x * 1e3).tolist(),
            "tensions_n": self._tensions_now(),
            "stiffness_matrix_n_per_mm": (stiffness * 1e-3).tolist(),
            "mechanical_energy_j": self.mechanical_energy_j(),
            "stiffness_checks": list(self._stiffness_checks),
        }

    # --- truth helpers and fixtures -------------------------------------------------------

    def true_stiffness_n_per_m(self, slider_positions_m: Sequence[float]) -> np.ndarray:
        """True Cartesian stiffness (2, 2) (N/m) at the equilibrium of six slider positions (m).

        Positions in axis order; the equilibrium leaves friction and disturbance out.
        """
        l1, l2 = split_sliders(slider_positions_m)
        x = model.forward_kinetostatics(self.robot, l1, l2, (self._ee.x_m, self._ee.y_m))
        return model.stiffness_matrix(self.robot, l1, l2, x)

    def _apply_force(self, action: str, argument: str) -> str:
        """Hang the force "fx,fy" (N) on the end-effector; note the true K on new sliders."""
        try:
            fx, fy = (float(part) for part in argument.split(","))
        except ValueError:
            raise ValueError(f"cable plant: {action!r}: expected apply_force:<fx_n>,<fy_n>") \
                from None
        self._applied_n = (fx, fy)
        sliders_m = [s.position_m for s in self._sliders]
        last = self._stiffness_checks[-1]["slider_positions_mm"] if self._stiffness_checks \
            else None
        if (fx, fy) != (0.0, 0.0) and (last is None or max(
                abs(a * 1e3 - b) for a, b in zip(sliders_m, last.values(), strict=True)) > 0.01):
            k = self.true_stiffness_n_per_m(sliders_m)
            self._stiffness_checks.append({
                "slider_positions_mm": {a: p * 1e3 for a, p in zip(AXES, sliders_m,
                                                                   strict=True)},
                "stiffness_matrix_n_per_mm": (k * 1e-3).tolist(),
                "eigenvalues_n_per_mm": (np.linalg.eigvalsh(k) * 1e-3).tolist()})
        return f"force ({fx:g}, {fy:g}) N applied to the end-effector"

    def mechanical_energy_j(self) -> float:
        """Kinetic energy of carriages and end-effector plus energy in springs and stops (J)."""
        springs = float(model.potential_energy(self.robot, *self._configuration()))
        sliders = sum(0.5 * s.mass_kg * s.velocity_m_s**2 + s.stop_energy_j()
                      for s in self._sliders)
        return springs + sliders + self._ee.kinetic_energy_j()

    def add_step_listener(self, listener: Callable[[], None]) -> None:
        """Call `listener()` after every step (the simulated tracker samples the pose so)."""
        self._listeners.append(listener)

    # --- internals ------------------------------------------------------------------------

    def _configuration(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Current (l1, l2, x) in the model's arrays (m); reuses preallocated buffers."""
        s, l1, l2, x = self._sliders, self._l1, self._l2, self._x
        l1[0], l1[1], l1[2] = s[0].position_m, s[2].position_m, s[4].position_m
        l2[0], l2[1], l2[2] = s[1].position_m, s[3].position_m, s[5].position_m
        x[0], x[1] = self._ee.x_m, self._ee.y_m
        return l1, l2, x

    def _tensions_now(self) -> list[float]:
        """True cable tensions (N) at the current state."""
        return self._cable_state()[0]

    def _cable_state(self) -> tuple[list[float], tuple[list[float], list[float]]]:
        """Tensions (N) and pulling map rows (ux, uy) (unit vectors from the EE to the
        pulleys), on the one-configuration fast path (models.cable_point: every substep)."""
        s, ee = self._sliders, self._ee
        tensions, ux, uy = cable_point.cable_state(
            self.robot, (s[0].position_m, s[2].position_m, s[4].position_m),
            (s[1].position_m, s[3].position_m, s[5].position_m), ee.x_m, ee.y_m)
        return tensions, (ux, uy)

    def _check_limits(self, tensions: list[float]) -> None:
        """Raise PlantLimitError on the step a spring or a hard-stop limit is first exceeded."""
        over = [f > f_max for f, f_max in zip(tensions, self._max_tension_n, strict=True)]
        crashed = [s.crashing for s in self._sliders]
        if over == self._over_extended and crashed == self._crashed:
            return
        springs = [i for i in range(3) if over[i] and not self._over_extended[i]]
        axes = [a for a in range(6) if crashed[a] and not self._crashed[a]]
        self._over_extended, self._crashed = over, crashed
        if not springs and not axes:
            return
        max_mm = self.robot.max_spring_extension_m * 1e3
        limit_n = self.params.slider.hard_stop_force_limit_n
        problems = [f"spring {i + 1} over-extended: "
                    f"{tensions[i] / self.robot.spring_rate_n_per_m[i] * 1e3:.1f} mm > "
                    f"{max_mm:g} mm" for i in springs]
        problems += [f"{AXES[a]} driven into its hard stop at "
                     f"{self._sliders[a].position_m * 1e3:.1f} mm: "
                     f"{abs(self._sliders[a].contact_force_n):.0f} N > {limit_n:g} N"
                     for a in axes]
        if springs or len(axes) > 1:
            raise PlantLimitError("; ".join(problems))
        axis = axes[0]
        at_low_end = self._sliders[axis].contact_force_n > 0.0
        raise PlantLimitError(problems[0], axis=axis,
                              emcy_code=NEGATIVE_END_ERROR if at_low_end else POSITIVE_END_ERROR)
