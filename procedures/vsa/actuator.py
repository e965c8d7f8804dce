"""The VSA-HD as its procedures drive it, through the drivers only.

Nodes by name (bench/configs/vsa-hd.toml): drives "motor1" (q1, moves the link) and "motor2"
(q2, the stiffness preset), the output encoder "output" and the clamp's torque sensor
"clamp_torque". Angles are the paper's: th1, th2 after the first stage (drive angle / stage
ratio), the link angle q from the output encoder. The drives' angles count from where they
stood at `enable`: a procedure starts with the actuator relaxed (preset 0, the bar hanging),
wherever the drives' position counters were at power-up or the last run left them. Both
drives run in CST under the master's position loop (procedures.vsa.position_loop); a motor
can instead take an open-loop torque (maximum activation, braking, ramps).

Every cycle records the signals below (SI); `phase` names the step a procedure is in
(`Phase`, recorded as its lower-case name). A link angle beyond `link_limit_rad` aborts the
run before the hard stops.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager

from drivers.encoder import Encoder
from drivers.errors import SafetyLimitError
from drivers.force_sensor import ForceSensor
from drivers.safe_stop import stop_drives
from models import vsa
from procedures.base import NodeRole, RunContext, require_node
from procedures.vsa.dut_check import (
    DutMismatchError,
    SpringMonitor,
    link_excursion_mismatch,
    spring_mismatch,
)
from procedures.vsa.paths import Plan, link_plan, preset_plan
from procedures.vsa.position_loop import PositionPid, design_pid
from protocols.cia402 import Mode

MOTOR1, MOTOR2, OUTPUT, CLAMP = "motor1", "motor2", "output", "clamp_torque"
VSA_NODES: Mapping[str, NodeRole] = {MOTOR1: NodeRole.DRIVE, MOTOR2: NodeRole.DRIVE,
                                     OUTPUT: NodeRole.ENCODER, CLAMP: NodeRole.FORCE_SENSOR}
"""The nodes every VSA-HD procedure works with: both motors, the link encoder, the clamp."""
TRACE_COLUMNS = ("time_s", "th1_rad", "th2_rad", "link_rad", "clamp_torque_nm",
                 "motor1_torque_nm", "motor2_torque_nm")
"""Columns of a `capture()` trace (s, rad, rad, rad, N m, N m, N m; torques commanded)."""
MONITOR_STRIKES = 3
"""Cycles in a row a mismatch must show before a watched plan stops."""


class Phase(enum.IntEnum):
    """What the actuator is doing, recorded as the `phase` signal."""

    HOLD = 0
    PRESET_MOVE = 1
    SWEEP = 2
    ACTIVATION = 3
    BRAKE = 4
    CLAMP_RAMP = 5
    SPEED_RUN = 6
    PARK = 7


MONITORED = frozenset({Phase.PRESET_MOVE, Phase.PARK})
"""Phases whose plans the spring monitor watches (procedures.vsa.dut_check): the preset
moves, which preload the springs; the plan holds the unloaded link at 0 rad there."""


class VsaActuator:
    """Both motors under the position loop, the link encoder and the clamp sensor.

    model: the described actuator (gear ratios, springs) used for the loop design and for
    planning; link_inertia_kg_m2: described link inertia (bar and test mass) the motor-1 loop
    is designed with; bandwidth_hz: position-loop crossover; link_limit_rad: the largest
    |link angle| allowed (rad); monitor: the check of motor 2 against the described springs
    in preset moves, and preset_link_band_rad the largest |link angle| a preset
    move may show (None: not watched).
    """

    def __init__(self, ctx: RunContext, model: vsa.VsaParams, link_inertia_kg_m2: float,
                 bandwidth_hz: float, link_limit_rad: float,
                 monitor: SpringMonitor | None = None,
                 preset_link_band_rad: float = math.inf) -> None:
        self.ctx = ctx
        self.model = model
        self.monitor = monitor
        self.preset_link_band_rad = preset_link_band_rad
        self.stage = model.stage_ratio
        self.drives = (ctx.drives[MOTOR1], ctx.drives[MOTOR2])
        self.encoder = require_node(ctx, OUTPUT, Encoder, "output encoder")
        self.clamp = require_node(ctx, CLAMP, ForceSensor, "clamp torque sensor")
        self.link_limit_rad = link_limit_rad
        reflected = link_inertia_kg_m2 / model.motor_to_link_ratio**2
        inertias = (model.motor1.rotor_inertia_kg_m2 + reflected,
                    model.motor2.rotor_inertia_kg_m2)
        self.pids = tuple(PositionPid(design_pid(j, ctx.cycle_period_s, bandwidth_hz),
                                      drive.limits.torque_nm)
                          for j, drive in zip(inertias, self.drives, strict=True))
        self.phase = Phase.HOLD
        self._origin_rad = [0.0, 0.0]  # motor shafts at enable: th1 = th2 = 0 there
        self._reference_rad = [0.0, 0.0]  # motor shafts, the drives' own frame
        self._open_loop_nm: list[float | None] = [None, None]
        self._feedforward_nm = [0.0, 0.0]
        self._torque_nm = [0.0, 0.0]
        self._trace: list[tuple[float, ...]] | None = None

    # --- state ------------------------------------------------------------------------------
    @property
    def th1_rad(self) -> float:
        """Motor 1 after the first stage (rad)."""
        return self._stage_angle(0, self.drives[0].position_rad)

    @property
    def th2_rad(self) -> float:
        """Motor 2 after the first stage: the stiffness preset (rad)."""
        return self._stage_angle(1, self.drives[1].position_rad)

    @property
    def link_rad(self) -> float:
        """Link angle from the output encoder (rad, 0 with the bar hanging)."""
        return self.encoder.angle_rad

    @property
    def clamp_torque_nm(self) -> float:
        """Torque the link puts on the clamp (N m; 0 when unclamped)."""
        return self.clamp.force_n

    @property
    def references_rad(self) -> tuple[float, float]:
        """The loops' present references th1, th2 (rad, after the stage)."""
        reference = self._reference_rad
        return self._stage_angle(0, reference[0]), self._stage_angle(1, reference[1])

    def _stage_angle(self, motor: int, drive_rad: float) -> float:
        """A drive angle of `motor` (rad, the drive's frame) as th after the stage (rad)."""
        return (drive_rad - self._origin_rad[motor]) / self.stage

    @property
    def motor_torques_nm(self) -> tuple[float, float]:
        """The torques last commanded (N m at the shafts)."""
        return self._torque_nm[0], self._torque_nm[1]

    @property
    def max_torque_nm(self) -> tuple[float, float]:
        """The drives' torque limits (N m at the motor shafts)."""
        return self.drives[0].limits.torque_nm, self.drives[1].limits.torque_nm

    # --- commands ---------------------------------------------------------------------------
    def enable(self) -> None:
        """Both drives to CST and OPERATION ENABLED, holding where they are, which becomes
        th1 = th2 = 0; the link encoder and the clamp sensor read by SDO, so every value the
        actuator shows has come from the bus before the first cycle."""
        for drive in self.drives:
            drive.set_mode(Mode.CST)
            drive.enable()
        self._origin_rad = [drive.position_rad for drive in self.drives]
        self.encoder.read_raw()
        self.clamp.read_raw()
        self.hold_here()

    def hold_here(self, motors: Sequence[int] = (0, 1)) -> None:
        """Close the loop of `motors` (0: motor 1, 1: motor 2) at their present angles,
        bumpless: the integrator takes over the last torque, the feed-forward is dropped."""
        for m in motors:
            self._reference_rad[m] = self.drives[m].position_rad
            self._open_loop_nm[m] = None
            self._feedforward_nm[m] = 0.0
            self.pids[m].reset(self._torque_nm[m])

    def set_reference(self, th1_rad: float | None = None, th2_rad: float | None = None,
                      feedforward_nm: tuple[float, float] | None = None) -> None:
        """Position references after the first stage (rad), None keeping a motor's, and the
        loops' torque feed-forward (N m at the shafts; None keeps it)."""
        for m, angle in enumerate((th1_rad, th2_rad)):
            if angle is not None:
                self._reference_rad[m] = self._origin_rad[m] + angle * self.stage
        if feedforward_nm is not None:
            self._feedforward_nm = list(feedforward_nm)

    def set_open_loop(self, motor: int, torque_nm: float) -> None:
        """Drive `motor` (0 or 1) with `torque_nm` (N m, shaft) instead of its loop."""
        self._open_loop_nm[motor] = torque_nm

    def cycle(self) -> None:
        """One cycle: loop torques to the drives, SYNC, link guard, signals."""
        for m, drive in enumerate(self.drives):
            torque = self._open_loop_nm[m]
            if torque is None:
                torque = self.pids[m].torque_nm(self._reference_rad[m] - drive.position_rad,
                                                self._feedforward_nm[m])
            self._torque_nm[m] = torque
            drive.set_target_torque(torque)
        self.ctx.cycle()
        link = self.link_rad
        if abs(link) > self.link_limit_rad:
            raise SafetyLimitError("link angle", link, (-self.link_limit_rad,
                                                        self.link_limit_rad), "rad")
        th1, th2 = self.th1_rad, self.th2_rad
        clamp = self.clamp_torque_nm
        th1_reference, th2_reference = self.references_rad
        self.ctx.record(th1_rad=th1, th2_rad=th2, th1_reference_rad=th1_reference,
                        th2_reference_rad=th2_reference,
                        link_rad=link, clamp_torque_nm=clamp,
                        motor1_torque_nm=self._torque_nm[0], motor2_torque_nm=self._torque_nm[1],
                        phase=self.phase.name.lower())
        if self._trace is not None:
            self._trace.append((self.ctx.time_s, th1, th2, link, clamp, *self._torque_nm))

    @contextmanager
    def capture(self) -> Iterator[list[tuple[float, ...]]]:
        """Collect every cycle's `TRACE_COLUMNS` row in the yielded list during the block."""
        trace: list[tuple[float, ...]] = []
        self._trace = trace
        try:
            yield trace
        finally:
            self._trace = None

    def follow(self, plan: Plan, phase: Phase, watch: bool = True) -> None:
        """Track a plan's references and feed-forward, one sample a cycle; afterwards hold
        its last references with its last feed-forward. In the MONITORED phases (unless not
        `watch`) a mismatch with the described actuator stops the plan and goes back along
        it to its start: DutMismatchError."""
        self.phase = phase
        watched = watch and self.monitor is not None and phase in MONITORED
        strikes = 0
        for k, (th1, th2, (ff1, ff2)) in enumerate(zip(
                plan.th1_rad.tolist(), plan.th2_rad.tolist(), plan.feedforward_nm.tolist(),
                strict=True)):
            self.set_reference(th1, th2, (ff1, ff2))
            self.cycle()
            if watched:
                mismatch = self._mismatch(plan, k, phase)
                strikes = strikes + 1 if mismatch is not None else 0
                if mismatch is not None and strikes >= MONITOR_STRIKES:
                    self.follow(plan.back_from(k), phase, watch=False)
                    self.wait(0.1, phase)
                    raise mismatch

    def _mismatch(self, plan: Plan, k: int, phase: Phase) -> DutMismatchError | None:
        """The mismatch seen at sample k of a watched plan, if any."""
        assert self.monitor is not None
        what = f"moving the preset towards {plan.th2_rad[-1]:.4g} rad"
        link = self.link_rad
        if abs(link) > self.preset_link_band_rad:
            return link_excursion_mismatch(what, link, self.preset_link_band_rad)
        th2 = self.th2_rad
        needed = self.monitor.needed_nm(self.th1_rad, th2, link)
        torque = self._torque_nm[1]
        if self.monitor.excess_nm(torque, float(plan.inertial_nm[k, 1]), needed) > 0.0:
            return spring_mismatch(what, th2, torque, needed, self.monitor.kind)
        return None

    def move_preset(self, th2_rad: float, pace_rad_s: float, min_s: float,
                    phase: Phase = Phase.PRESET_MOVE, watch: bool = True) -> None:
        """Move the preset from its reference to th2 (rad) at the mean pace (rad/s), taking
        at least `min_s` (s), motor 1 holding the unloaded link at 0 (exact eq. 21); under
        the spring monitor unless not `watch` (a move that starts from an open-loop transfer,
        whose hand-over transient the monitor would take for a mismatch)."""
        start = self.references_rad[1]
        duration = max(min_s, abs(th2_rad - start) / pace_rad_s)
        self.follow(preset_plan(self.model, start, th2_rad, duration, self.ctx.cycle_period_s),
                    phase, watch)

    def move_link(self, link_rad: float, duration_s: float, load: vsa.LinkLoad,
                  mass_hung: bool, phase: Phase = Phase.HOLD) -> None:
        """Move the link from where it is to `link_rad` (rad) in `duration_s` (s) at the
        present preset reference, holding it against gravity."""
        self.follow(link_plan(self.model, load, mass_hung, self.references_rad[1],
                              self.link_rad, link_rad, duration_s, self.ctx.cycle_period_s),
                    phase)

    def park(self, pace_rad_s: float, min_s: float) -> None:
        """Leave the actuator relaxed: preset 0 (springs unloaded), link hanging at 0."""
        self.move_preset(0.0, pace_rad_s, min_s, Phase.PARK)
        self.wait(0.1, Phase.PARK)

    def disable(self) -> None:
        """Both drives safely stopped and disabled (before a long analysis: the loop runs
        on the master, so it must not be left holding without cycles)."""
        stop_drives(self.drives, self.ctx.cycle)

    def wait(self, duration_s: float, phase: Phase = Phase.HOLD) -> None:
        """Hold the present references for `duration_s` (s)."""
        self.phase = phase
        for _ in range(self.cycles(duration_s)):
            self.cycle()

    def cycles(self, duration_s: float) -> int:
        """Number of cycles in `duration_s` (s), at least 1."""
        return max(1, round(duration_s / self.ctx.cycle_period_s))
