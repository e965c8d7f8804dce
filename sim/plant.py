"""The physics behind the virtual devices: the Plant protocol every bench plant implements."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

from protocols.emcy import GENERIC_ERROR
from protocols.errors import RunAbortedError


class PlantLimitError(RunAbortedError):
    """The plant left its physical envelope (hard stop, slack cable, spring over-extension).

    SimBench turns it into a fault with EMCY `emcy_code` on the drive of `axis`, or on every
    drive when `axis` is None.
    """

    def __init__(self, message: str, *, axis: int | None = None,
                 emcy_code: int = GENERIC_ERROR) -> None:
        super().__init__(message)
        self.axis = axis
        self.emcy_code = emcy_code


class Plant(Protocol):
    """Physics behind the virtual devices. SI units. Axis i is the motor shaft a drive drives."""

    time_s: float

    @property
    def axes(self) -> tuple[str, ...]:
        """The names of the motor shafts, in axis order."""
        ...

    @property
    def sensor_names(self) -> tuple[str, ...]:
        """The sensors `read_sensor` offers."""
        ...

    def axis_inertia_kg_m2(self, axis: int) -> float:
        """Inertia a drive on `axis` sees at the motor shaft (kg m^2), for its servo tuning, as
        an integrator commissions a real drive on its motor."""
        ...

    def axis_position_rad(self, axis: int) -> float:
        """Motor-shaft angle of `axis` (rad)."""
        ...

    def axis_velocity_rad_s(self, axis: int) -> float:
        """Motor-shaft speed of `axis` (rad/s)."""
        ...

    def step(self, dt_s: float, torques_nm: Sequence[float]) -> None:
        """Advance by one inner step of `dt_s` (s) under the motor torques (N m), one per axis."""
        ...

    def read_sensor(self, name: str) -> float:
        """A sensor quantity in SI, e.g. "output_angle_rad" or "force_n"."""
        ...

    def operator_action(self, action: str) -> str:
        """Carry out an operator prompt (clamp the output, hang a mass); return what was done."""
        ...

    def truth(self) -> dict[str, object]:
        """Analytic truth for the results, read by the runtime only."""
        ...


@runtime_checkable
class FaultablePlant(Plant, Protocol):
    """A plant with faults of its own to inject (sim.faults FaultKind.PLANT)."""

    plant_faults: tuple[str, ...]
    """The faults `inject_fault` knows, e.g. "break_spring:1"."""

    def inject_fault(self, name: str) -> None:
        """Make fault `name` happen now; its PlantLimitError comes with the next step."""
        ...


@runtime_checkable
class SubstepPlant(Plant, Protocol):
    """A plant that runs a cycle's substeps in one call when the torques are known ahead.

    SimBench uses `advance` for such cycles and `step` for the others, so a subclass that
    changes what `step` does must change `advance` alike.
    """

    def advance(self, dt_s: float, torque_steps_nm: Sequence[Sequence[float]]) -> None:
        """The substeps of `dt_s` (s) under torque_steps_nm[axis][k] (N m): the same state,
        the same PlantLimitError at the same substep, as `step` once per substep."""
        ...

