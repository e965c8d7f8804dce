"""Modes of operation need nothing of a drive but the DriveHost protocol: here they run on a
bare host (the plain CiA 402 dictionary, servo loops, a shaft that stands still)."""

from __future__ import annotations

from dataclasses import dataclass, field

import pytest

from protocols.od import CIA402_EDS_PATH, load_od
from protocols.units import DriveUnits
from sim.canopen.od_store import ObjectStore
from sim.cia402.modes import FOLLOWING_ERROR, CyclicPosition, CyclicTorque
from sim.cia402.servo_loops import LoopGains, ServoLoops

DT_S = 1e-4


@dataclass
class BareHost:
    """A DriveHost without a drive: it records what the modes ask of it."""

    store: ObjectStore = field(default_factory=lambda: ObjectStore(load_od(CIA402_EDS_PATH, 1), 1))
    loops: ServoLoops = field(default_factory=lambda: ServoLoops(LoopGains(10.0, 0.01, 1.0), 1.0))
    units: DriveUnits = field(default_factory=lambda: DriveUnits(4096, 500_000))
    position: float = 0.0
    refuse_targets: bool = False
    faults: list[int] = field(default_factory=list)

    def position_rad(self) -> float:
        return self.position

    def velocity_rad_s(self) -> float:
        return 0.0

    def set_position(self, position_rad: float) -> float:
        shift = self.position - position_rad
        self.position = position_rad
        return shift

    def accepted_target(self, increments: int) -> int | None:
        return None if self.refuse_targets else increments

    def raise_fault(self, error_code: int) -> None:
        self.faults.append(error_code)


def test_cst_follows_its_target_torque_through_the_current_loop():
    host = BareHost()
    mode = CyclicTorque(host)
    mode.start()
    host.store.set(0x6071, 0, 200)  # 20 % of 0.5 N m
    mode.begin_cycle(1e-3)
    tau = host.loops.gains.current_time_constant_s
    assert mode.torque_nm(DT_S) == pytest.approx(0.1 * DT_S / (tau + DT_S))
    for _ in range(50):
        torque = mode.torque_nm(DT_S)
    assert torque == pytest.approx(0.1, rel=1e-6)


def test_csp_asks_its_host_about_targets_and_reports_following_errors():
    host = BareHost(refuse_targets=True)
    mode = CyclicPosition(host)
    mode.start()
    host.store.set(0x607A, 0, 4096)
    mode.begin_cycle(1e-3)
    mode.end_cycle()
    assert host.faults == []  # a refused target is no demand: nothing to follow
    host.refuse_targets = False
    host.store.set(0x6065, 0, 100)  # following error window (increments)
    mode.begin_cycle(1e-3)
    mode.end_cycle()  # the shaft stands still, one revolution short
    assert host.faults == [FOLLOWING_ERROR]
