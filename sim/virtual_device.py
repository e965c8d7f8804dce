"""What SimBench needs from a virtual device: a slave node plus its part in the cycle."""

from __future__ import annotations

from collections.abc import Callable
from typing import ClassVar

from protocols.objects import COMMUNICATION_CYCLE_PERIOD, INTERPOLATION_TIME_PERIOD
from sim.canopen.slave import SlaveNode
from sim.plant import Plant


class VirtualDevice:
    """A simulated CANopen node behind the bus, reading the plant once per cycle.

    The cycle SimBench runs at every SYNC: begin_cycle (after the synchronous RPDOs are
    applied), the plant substeps, end_cycle (before the TPDOs go out).
    """

    kind: ClassVar[str]

    def __init__(self, node: SlaveNode) -> None:
        self.node = node

    def bind(self, plant: Plant) -> None:
        """Resolve the plant axes and sensors this device uses (once, before the first cycle)."""

    def begin_cycle(self, dt_s: float) -> None:
        """A cycle of `dt_s` seconds starts: take over the set-points."""

    def end_cycle(self) -> None:
        """The plant has advanced: refresh the process data the TPDOs carry."""

    def raise_fault(self, error_code: int) -> None:
        """Signal an error (fault injection, plant limit): EMCY with `error_code`."""
        self.node.emcy.signal(error_code)

    def cycle_period_ns(self) -> int:
        """Communication cycle period the device is configured for (ns), 0 when unset.

        From 0x1006 (us) when the dictionary has it, else from 0x60C2 (value * 10^index s),
        as on a real EPOS4, which has no 0x1006.
        """
        store = self.node.store
        if store.has(COMMUNICATION_CYCLE_PERIOD):
            return store.integer(COMMUNICATION_CYCLE_PERIOD) * 1000
        if store.has(INTERPOLATION_TIME_PERIOD, 1) and store.has(INTERPOLATION_TIME_PERIOD, 2):
            value = store.integer(INTERPOLATION_TIME_PERIOD, 1)
            exponent = store.integer(INTERPOLATION_TIME_PERIOD, 2) + 9
            return value * 10 ** exponent if exponent >= 0 else value // 10 ** -exponent
        return 0


class VirtualDrive(VirtualDevice):
    """A device that drives plant axis `axis` with a motor torque computed every substep.

    `torque_nm(dt_s)` is the active torque law; drives rebind it when their state or mode
    changes, so SimBench calls it without any dispatch in between. `torque_steps(dt_s,
    count)` gives a whole cycle's substep torques at once where they do not depend on the
    plant within the cycle, else None.
    """

    axis: int
    torque_nm: Callable[[float], float]
    torque_steps: Callable[[float, int], list[float] | None]
