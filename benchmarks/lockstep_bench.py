"""StiffBench's lock-step bench in the shape the peer benchmark measures (`--extra`).

The peer's scenario on StiffBench's own stack: 3 EPOS4 drives (nodes 1-3) in CST on free
motors (rotor 1e-5 kg m^2, viscous 1e-5 N m s/rad, no Coulomb friction), a PD law on the master
per drive, a setpoint square wave of +-0.5/1.0/1.5 rad switching every 0.5 simulated s, 1 kHz.
The simulated devices (sim) and the master (drivers) share one in-process channel (the
`direct` interface an in-process run uses; `interface="virtual"` for python-can's) and ONE
thread: the master's network pumps the simulated bench whenever its own queue
is empty. Per cycle: SYNC, 6 TPDOs (TPDO1 statusword+position+torque, TPDO2 velocity), 3 RPDOs
(controlword+target torque+target position) — the same 10 frames as the peer (DLCs 0/8/4/8
against the peer's 0/6/4/4).

    PYTHONPATH=. python ../shared/benchmarks/peer_canopen_lockstep.py \
        --extra benchmarks.lockstep_bench:make_bench
"""

from __future__ import annotations

import can

from bench.clock import LockstepClock
from drivers.drive_config import DriveConfig
from drivers.drive_limits import DriveLimits
from drivers.epos import Epos4Drive
from drivers.network import MasterNetwork
from protocols.cia402 import Mode, State
from protocols.od import EPOS4_EDS_PATH, load_od
from protocols.units import DriveUnits
from sim.epos.drive import VirtualEpos4
from sim.plants.free_motor import FreeMotorParams, FreeMotorPlant
from sim.simbench import SimBench

NODE_IDS = (1, 2, 3)
CYCLE_PERIOD_S = 1e-3
SUBSTEPS = 10
MOTOR = FreeMotorParams(inertia_kg_m2=1e-5, viscous_nm_s_per_rad=1e-5, coulomb_nm=0.0)
UNITS = DriveUnits(increments_per_rev=628_319, rated_torque_uNm=50_000)
"""About 1e-5 rad per increment (the peer's resolution); 50 mN m rated torque."""
LIMITS = DriveLimits(position_rad=(-3.0, 3.0), velocity_rad_s=500.0, torque_nm=0.1)
NATURAL_FREQ_RAD_S = 50.0
DAMPING_RATIO = 0.8
KP_NM_PER_RAD = MOTOR.inertia_kg_m2 * NATURAL_FREQ_RAD_S ** 2
KD_NM_S_PER_RAD = (2 * DAMPING_RATIO * NATURAL_FREQ_RAD_S * MOTOR.inertia_kg_m2
                   - MOTOR.viscous_nm_s_per_rad)
AMPLITUDE_RAD = {1: 0.5, 2: 1.0, 3: 1.5}
STEP_CYCLES = 500
SETTLE_TOLERANCE_RAD = 2e-3

Check = tuple[str, bool, str]


def setpoint_rad(cycle: int, node_id: int) -> float:
    """The square-wave setpoint of drive `node_id` in cycle `cycle` (rad)."""
    sign = 1.0 if (cycle // STEP_CYCLES) % 2 == 0 else -1.0
    return sign * AMPLITUDE_RAD[node_id]


class StiffbenchLockstep:
    """Simulated drives + master drivers + lock-step clock, pumped by one thread."""

    name = "stiffbench"
    kind = "lockstep"

    def __init__(self, channel: str, *, trace: bool = False, interface: str = "direct") -> None:
        self.interface = interface
        self.sim_bus = can.Bus(interface=interface, channel=channel)
        self.master_bus = can.Bus(interface=interface, channel=channel)
        plant = FreeMotorPlant([MOTOR] * len(NODE_IDS))
        devices = [VirtualEpos4(nid, i, increments_per_rev=UNITS.increments_per_rev,
                                rated_torque_uNm=UNITS.rated_torque_uNm,
                                nominal_inertia_kg_m2=MOTOR.inertia_kg_m2)
                   for i, nid in enumerate(NODE_IDS)]
        self.sim = SimBench(self.sim_bus, devices, plant, substeps=SUBSTEPS,
                            default_cycle_period_s=CYCLE_PERIOD_S)
        self.frames_traced = 0
        self.network = MasterNetwork(self.master_bus, idle=self.sim.poll,
                                     on_frame=self._count if trace else None)
        config = DriveConfig(cycle_period_s=CYCLE_PERIOD_S)
        self.drives = [Epos4Drive(self.network, nid, load_od(EPOS4_EDS_PATH, nid), UNITS, LIMITS,
                                 config) for nid in NODE_IDS]
        self.sim.power_on()
        for drive in self.drives:
            drive.configure()
            drive.set_mode(Mode.CST)
            drive.enable()
        self.clock = LockstepClock(self.network, CYCLE_PERIOD_S, self.drives)
        self.cycles = 0
        self.bad_status = 0
        self.traces: dict[int, list[float]] = {nid: [] for nid in NODE_IDS}

    def _count(self, _msg: can.Message, _is_tx: bool) -> None:
        self.frames_traced += 1

    def cycle(self) -> None:
        """One lock-step cycle: SYNC, every TPDO, PD law, RPDOs."""
        k = self.cycles
        self.clock.cycle()
        for drive in self.drives:
            if drive.state is not State.OPERATION_ENABLED:
                self.bad_status += 1
            position = drive.position_rad
            self.traces[drive.node_id].append(position)
            drive.set_target_torque(KP_NM_PER_RAD * (setpoint_rad(k, drive.node_id) - position)
                                    - KD_NM_S_PER_RAD * drive.velocity_rad_s)
            drive.send_rpdos()
        self.cycles = k + 1

    def checks(self) -> list[Check]:
        """Status every cycle, settling on every step, and bit-identical replay."""
        n = self.cycles
        step_ends = range(STEP_CYCLES - 1, n, STEP_CYCLES)
        worst = max((abs(self.traces[nid][k] - setpoint_rad(k, nid))
                     for nid in NODE_IDS for k in step_ends), default=float("inf"))
        replay_cycles = min(n, 2000)
        replay = StiffbenchLockstep(f"{self.sim_bus.channel_info}-replay",
                                    interface=self.interface)
        try:
            for _ in range(replay_cycles):
                replay.cycle()
        finally:
            replay.close()
        identical = all(replay.traces[nid] == self.traces[nid][:replay_cycles]
                        for nid in NODE_IDS)
        return [
            ("statusword reports operation enabled in every cycle", self.bad_status == 0,
             f"{n} cycles, {self.bad_status} wrong"),
            (f"PD loop settles within {SETTLE_TOLERANCE_RAD * 1e3:g} mrad at each step end",
             len(step_ends) >= 2 and worst <= SETTLE_TOLERANCE_RAD,
             f"{len(step_ends)} steps, worst |error| {worst * 1e3:.3f} mrad"),
            ("a second bench replays the first cycles bit for bit", identical,
             f"{replay_cycles} cycles x {len(NODE_IDS)} drives"),
        ]

    def close(self) -> None:
        """Disable the drives and shut both buses down."""
        for drive in self.drives:
            drive.safe_stop(step=self.clock.cycle)
        self.master_bus.shutdown()
        self.sim_bus.shutdown()


def make_bench(channel: str) -> StiffbenchLockstep:
    """The peer benchmark's FACTORY(channel)."""
    return StiffbenchLockstep(channel)


make_bench.name = "stiffbench"  # type: ignore[attr-defined]
