"""The cable robot as a procedure drives it: six slider axes, force sensor, tracker.

Sliders are addressed in the planner's order (l11, l21, l31, l12, l22, l32; side i's cable
anchor i1 and pulley i2) and in metres, as the slider axes take them. Every command
of the six goes through the ExtensionGuard before any driver gets it, every cycle through the
CableMonitor, and every cycle is recorded (signals in SI, one column per quantity).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from drivers.errors import BusTimeout
from drivers.force_sensor import ForceSensor
from drivers.slider import SliderAxis
from drivers.tracker import Tracker
from models.cable_robot import CableRobotParams
from procedures.base import NodeRole, ProcedureAbortError, RunContext, require_node
from procedures.cable.guard import ExtensionGuard
from procedures.cable.monitor import CableMonitor
from protocols.cia402 import Mode

Array = NDArray[np.float64]

SLIDER_NODES = ("slider11", "slider21", "slider31", "slider12", "slider22", "slider32")
"""Node names of the sliders in planner order: l1 of sides 1-3, then l2 of sides 1-3."""
FORCE_SENSOR_NODE = "force_sensor"
TRACKER_NODE = "tracker"


def cable_nodes(*, force_sensor: bool, tracker: bool) -> dict[str, NodeRole]:
    """The nodes a cable-robot procedure needs: the six sliders, and the in-line force sensor
    and the motion-capture tracker where it uses them."""
    nodes = dict.fromkeys(SLIDER_NODES, NodeRole.SLIDER)
    if force_sensor:
        nodes[FORCE_SENSOR_NODE] = NodeRole.FORCE_SENSOR
    if tracker:
        nodes[TRACKER_NODE] = NodeRole.TRACKER
    return nodes
SPEED_RESERVE = 0.95
"""Moves stay below this fraction of the slider speed limit, so rounding never trips it."""


@dataclass(frozen=True)
class RigSettings:
    """Safety settings of a rig: guard margin (m) from slack and maximum extension, the
    measured extension (m) at or below which a cable counts as slack (see
    CablePlanningParameters.slack_extension_mm), the longest tracker gap (s), how far (m)
    below the maximum extension the monitor already counts a cable as over-extended (the
    model's uncertainty of an extension, so that the monitor names it before the spring); and
    how the sliders home on their switches: search and approach speeds (m/s), acceleration
    (m/s^2), the longest it may take (s)."""

    guard_margin_m: float = 0.001
    slack_extension_m: float = -0.005
    tracker_max_gap_s: float = 0.1
    over_extension_margin_m: float = 0.0
    homing_search_speed_m_s: float = 0.010
    homing_approach_speed_m_s: float = 0.002
    homing_acceleration_m_s2: float = 0.1
    homing_timeout_s: float = 10.0


@dataclass(frozen=True)
class Window:
    """Averages over a hold: sliders (6,) (m), force (N), tracked pose (2,) (m) with its
    standard error (2,) (m, from the frames' scatter; NaN under two frames), frames."""

    sliders_m: Array
    force_n: float
    pose_m: Array
    frames: int
    pose_stderr_m: Array


@dataclass(frozen=True)
class FollowRecord:
    """A followed plan: tracker frames (capture time s, position m) and the commanded pose
    (m) at each frame's capture time."""

    frame_times_s: Array      # (m,)
    tracked_m: Array          # (m, 2)
    commanded_m: Array        # (m, 2)


def require_tracker(ctx: RunContext) -> Tracker:
    """The motion-capture tracker; ProcedureAbortError when the bench has none."""
    tracker = ctx.nodes.get(TRACKER_NODE)
    if not isinstance(tracker, Tracker):
        raise ProcedureAbortError(f"no motion-capture tracker: this procedure needs node "
                                  f"'{TRACKER_NODE}', which the bench does not provide (a "
                                  f"simulated tracker is served in-process only)")
    return tracker


class CableRig:
    """Guarded, monitored, recorded access to the cable robot's nodes for one run."""

    def __init__(self, ctx: RunContext, params: CableRobotParams, settings: RigSettings, *,
                 use_tracker: bool, extra_signals: Iterable[str] = ()) -> None:
        self.ctx = ctx
        self.settings = settings
        self.sliders = tuple(require_node(ctx, name, SliderAxis, "slider axis")
                             for name in SLIDER_NODES)
        self.tracker = require_tracker(ctx) if use_tracker else None
        self.force_sensor = (require_node(ctx, FORCE_SENSOR_NODE, ForceSensor, "force sensor")
                             if FORCE_SENSOR_NODE in ctx.nodes else None)
        low = max(s.slider_limits.travel_m[0] for s in self.sliders)
        high = min(s.slider_limits.travel_m[1] for s in self.sliders)
        speed_m_s = min(s.slider_limits.max_speed_m_s for s in self.sliders)
        self.max_speed_m_s = speed_m_s
        unknown = np.full(6, math.nan)  # until `enable` has the sliders' positions
        self.guard = ExtensionGuard(params, (low, high), speed_m_s * ctx.cycle_period_s,
                                    settings.guard_margin_m, unknown,
                                    upper_margin_m=settings.over_extension_margin_m)
        self.monitor = CableMonitor(params, settings.tracker_max_gap_s,
                                    settings.slack_extension_m,
                                    settings.over_extension_margin_m)
        self.target_m = unknown.copy()
        self.pose_m: Array | None = None
        """Last valid tracked end-effector position (m), None before the first one."""
        self.signals: dict[str, float | bool | str] = dict.fromkeys(
            self._signal_names(extra_signals), math.nan)
        self.signals["tracker_valid"] = False  # a flag: no valid frame yet (or no tracker)
        self._frames: list[tuple[float, float, float]] = []
        self._collect = False

    @staticmethod
    def _signal_names(extra: Iterable[str]) -> list[str]:
        return [*(f"{n}_target_m" for n in SLIDER_NODES), *(f"{n}_position_m" for n in
                                                             SLIDER_NODES),
                "tracker_x_m", "tracker_y_m", "tracker_valid", "extension_1_m",
                "extension_2_m", "extension_3_m", "cable_force_n", "commanded_x_m",
                "commanded_y_m", *extra]

    # --- state --------------------------------------------------------------------------
    def positions_m(self) -> Array:
        """Measured slider positions (6,) (m), planner order."""
        return np.array([s.position_m for s in self.sliders])

    def ee_pose_m(self) -> Array | None:
        """The end-effector pose (m): the clamp pose when clamped, else the last tracked."""
        return self.guard.clamp_m if self.guard.clamp_m is not None else self.pose_m

    def force_n(self) -> float:
        """The in-line force sensor's reading (N); NaN without a sensor."""
        return math.nan if self.force_sensor is None else self.force_sensor.force_n

    # --- commands -----------------------------------------------------------------------
    def enable(self) -> None:
        """Every slider homed (`home`), then to CSP and OPERATION ENABLED, holding where it
        is: the commands start from the positions the drives report."""
        self.home()
        for slider in self.sliders:
            slider.set_mode(Mode.CSP)
            slider.enable()
        self.cycle()
        self.target_m = self.positions_m()
        self.guard.last_m = self.target_m.copy()

    def home(self) -> None:
        """All six sliders home on their rails' switches at once, so that their positions
        are the rail's, wherever they powered up (incremental encoders read 0 there);
        BusTimeout when they are not all home within the homing timeout."""
        settings = self.settings
        for slider in self.sliders:
            slider.start_homing_on_switch(settings.homing_search_speed_m_s,
                                          settings.homing_approach_speed_m_s,
                                          settings.homing_acceleration_m_s2)
        for _ in range(max(1, math.ceil(settings.homing_timeout_s / self.ctx.cycle_period_s))):
            self.ctx.cycle()
            if all(slider.homing_attained() for slider in self.sliders):
                break
        else:
            raise BusTimeout("every slider to home on its rail's switch",
                             settings.homing_timeout_s)
        for slider in self.sliders:
            slider.finish_homing()

    def command(self, sliders_m: ArrayLike) -> None:
        """Six slider set-points (m), guarded, for the next cycle."""
        s = np.asarray(sliders_m, dtype=float)
        if np.array_equal(s, self.target_m):
            return
        self.guard.check(s)
        for slider, value in zip(self.sliders, s, strict=True):
            slider.set_target_m(float(value))
        self.target_m = s.copy()

    def cycle(self) -> None:
        """One bus cycle, then the monitors and one recorded row."""
        self.ctx.cycle()
        signals = self.signals
        if self.tracker is not None:
            sample = self.tracker.poll()
            self.monitor.tracker_frame(sample)
            if sample.valid:
                self.pose_m = np.array([sample.x_m, sample.y_m])
                if self._collect and (not self._frames or self._frames[-1][0] != sample.time_s):
                    self._frames.append((sample.time_s, sample.x_m, sample.y_m))
            signals.update(tracker_x_m=sample.x_m, tracker_y_m=sample.y_m,
                           tracker_valid=bool(sample.valid))
        positions = self.positions_m()
        pose = self.ee_pose_m()
        if pose is not None:
            extensions = self.monitor.extensions_m(positions, pose)
            signals.update(extension_1_m=extensions[0], extension_2_m=extensions[1],
                           extension_3_m=extensions[2])
        for k, name in enumerate(SLIDER_NODES):
            signals[f"{name}_target_m"] = self.target_m[k]
            signals[f"{name}_position_m"] = positions[k]
        signals["cable_force_n"] = self.force_n()
        self.ctx.record(**signals)

    # --- motions ------------------------------------------------------------------------
    def move_to(self, sliders_m: ArrayLike, speed_m_s: float) -> None:
        """All six sliders together to `sliders_m` (m) on a cosine profile peaking at
        `speed_m_s` (m/s), at most 95 % of the speed limit, for the slider that moves
        furthest."""
        start, goal = self.target_m.copy(), np.asarray(sliders_m, dtype=float)
        distance = float(np.max(np.abs(goal - start)))
        speed = min(speed_m_s, SPEED_RESERVE * self.max_speed_m_s)
        cycles = max(1, math.ceil(0.5 * math.pi * distance / (speed * self.ctx.cycle_period_s)))
        for k in range(1, cycles + 1):
            blend = 0.5 * (1.0 - math.cos(math.pi * k / cycles))
            self.command(start + blend * (goal - start))
            self.cycle()

    def hold(self, seconds: float) -> Window:
        """Hold the set-points for `seconds` (s); the averages over that time."""
        cycles = max(1, round(seconds / self.ctx.cycle_period_s))
        sliders, forces = np.zeros(6), 0.0
        self._frames, self._collect = [], True
        for _ in range(cycles):
            self.cycle()
            sliders += self.positions_m()
            forces += self.force_n()
        self._collect = False
        frames = np.array(self._frames).reshape(-1, 3)
        pose = frames[:, 1:].mean(axis=0) if len(frames) else np.full(2, math.nan)
        stderr = (frames[:, 1:].std(axis=0, ddof=1) / math.sqrt(len(frames))
                  if len(frames) > 1 else np.full(2, math.nan))
        return Window(sliders / cycles, forces / cycles, pose, len(frames), stderr)

    def follow(self, times_s: ArrayLike, sliders_m: ArrayLike, poses_m: ArrayLike,
               on_progress: Callable[[float], None] | None = None) -> FollowRecord:
        """Follow a plan: sliders (n, 6) (m) at times (n,) (s from now), linearly interpolated
        every cycle; the tracker frames with the plan's pose (n, 2) (m) at their times."""
        t, s, poses = (np.asarray(a, dtype=float) for a in (times_s, sliders_m, poses_m))
        period = self.ctx.cycle_period_s
        cycles = round((t[-1] - t[0]) / period)
        start_s = self.ctx.time_s
        self._frames, self._collect = [], True
        for k in range(1, cycles + 1):
            now = t[0] + k * period
            self.command([np.interp(now, t, s[:, j]) for j in range(6)])
            self.signals.update(commanded_x_m=float(np.interp(now, t, poses[:, 0])),
                                commanded_y_m=float(np.interp(now, t, poses[:, 1])))
            self.cycle()
            if on_progress is not None and k % 50 == 0:
                on_progress(k / cycles)
        self._collect = False
        self.signals.update(commanded_x_m=math.nan, commanded_y_m=math.nan)
        frames = np.array(self._frames).reshape(-1, 3)
        plan_times = frames[:, 0] - start_s + t[0]
        inside = (plan_times >= t[0]) & (plan_times <= t[-1])
        frames, plan_times = frames[inside], plan_times[inside]
        commanded = np.column_stack([np.interp(plan_times, t, poses[:, 0]),
                                     np.interp(plan_times, t, poses[:, 1])])
        return FollowRecord(frames[:, 0], frames[:, 1:], commanded)
