"""A simulated maxon EPOS4: the CiA 402 drive of sim.cia402 with the EPOS4's own ways.

What differs from CiA 402 (and from the plain drive):
- 0x6076 motor rated torque is in micro-N m, not mN m (the reference DCF holds 512871 for a
  0.51 N m motor), so per-mille torques scale with it;
- without 0x6072 (a real EPOS4 has none) the torque limit is the output current limit
  0x3001:02 relative to the nominal current 0x3001:01, times the rated torque;
- a target position beyond the software limits 0x607D is refused with fault 0x8A82
  (software position limit error) instead of being limited;
- homing offers the current-threshold methods -3 / -4 with 0x30B0-0x30B2 (sim.epos.homing).
Its dictionary is the EPOS4-style EDS shipped in protocols/data, or a DCF of a real one.
"""

from __future__ import annotations

from pathlib import Path
from typing import ClassVar

from protocols.cia402 import Mode
from protocols.objects import EPOS4_NOMINAL_CURRENT, EPOS4_OUTPUT_CURRENT_LIMIT
from protocols.od import EPOS4_EDS_PATH
from sim.cia402.drive import VirtualCia402Drive
from sim.cia402.modes import OperatingMode
from sim.cia402.servo_loops import LoopGains
from sim.epos.homing import CurrentThresholdHoming

SOFTWARE_LIMIT_ERROR = 0x8A82
"""EMCY / 0x603F code of the EPOS4's software position limit error."""


class VirtualEpos4(VirtualCia402Drive):
    """A simulated EPOS4 on plant axis `axis` (name or index).

    increments_per_rev: encoder quadrature counts per motor revolution.
    rated_torque_uNm: stored motor rated torque 0x6076 (micro-N m); None keeps the file's.
    gains: servo gains; default tuned for `nominal_inertia_kg_m2` (kg m^2).
    torque_constant_nm_per_a, homing_current_threshold_ma: motor data the homing threshold
    uses when the dictionary lacks 0x3001:05 / 0x30B2.
    power_on_position_rad, home_switch_sensor: the position actual (rad) at every power-on,
    the plant sensor wired as home switch (VirtualCia402Drive).
    """

    kind: ClassVar[str] = "epos4"
    rated_torque_unit_micro_nm: ClassVar[int] = 1
    homing_methods: ClassVar[frozenset[int]] = CurrentThresholdHoming.METHODS

    def __init__(self, node_id: int, axis: str | int = 0, *,
                 od_path: str | Path = EPOS4_EDS_PATH, increments_per_rev: int = 4096,
                 rated_torque_uNm: int | None = None,
                 gains: LoopGains | None = None, nominal_inertia_kg_m2: float = 1.0e-5,
                 torque_constant_nm_per_a: float = 0.1,
                 homing_current_threshold_ma: int = 500,
                 power_on_position_rad: float = 0.0,
                 home_switch_sensor: str | None = None) -> None:
        super().__init__(node_id, axis, od_path=od_path, increments_per_rev=increments_per_rev,
                         rated_torque_nm=None if rated_torque_uNm is None
                         else rated_torque_uNm * 1e-6,
                         gains=gains, nominal_inertia_kg_m2=nominal_inertia_kg_m2,
                         power_on_position_rad=power_on_position_rad,
                         home_switch_sensor=home_switch_sensor)
        self.torque_constant_nm_per_a = torque_constant_nm_per_a
        self.homing_current_threshold_ma = homing_current_threshold_ma

    def create_mode(self, mode: Mode) -> OperatingMode:
        """The CiA 402 modes, with the EPOS4's homing methods in HMM."""
        if mode is Mode.HMM:
            return CurrentThresholdHoming(self)
        return super().create_mode(mode)

    def _torque_limit_without_max_torque_nm(self) -> float:
        """The output current limit relative to the nominal current (0x3001:02 / 0x3001:01)
        times the rated torque, else the CiA 402 drive's."""
        store, rated_nm = self.node.store, self.units.rated_torque_nm
        if store.has(*EPOS4_OUTPUT_CURRENT_LIMIT) and store.integer(*EPOS4_NOMINAL_CURRENT):
            return (rated_nm * store.integer(*EPOS4_OUTPUT_CURRENT_LIMIT)
                    / store.integer(*EPOS4_NOMINAL_CURRENT))
        return super()._torque_limit_without_max_torque_nm()

    def accepted_target(self, increments: int) -> int | None:
        """EPOS4: a target beyond the software position limits faults with 0x8A82."""
        limits = self._software_limits()
        if limits is not None and not limits[0] <= increments <= limits[1]:
            self.raise_fault(SOFTWARE_LIMIT_ERROR)
            return None
        return increments
