"""What a CiA 402 drive is told at configuration: its settings (SI) and the SDO writes of them.

The writes carry the motor rated torque, the device's own limits (software position limits a
margin outside the safety range, velocity and torque limits at the safety limits), the
motion profile and what the drive does when it loses its master (0x6007, 0x605A), in the
drive's device units; the driver writes those the node's dictionary has writable.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

from drivers.canopen_node import NodeConfig
from drivers.drive_limits import DriveLimits
from protocols.objects import (
    ABORT_CONNECTION_OPTION_CODE,
    FOLLOWING_ERROR_WINDOW,
    MAX_PROFILE_VELOCITY,
    MAX_TORQUE,
    MOTOR_RATED_TORQUE,
    PROFILE_ACCELERATION,
    PROFILE_DECELERATION,
    PROFILE_VELOCITY,
    QUICK_STOP_DECELERATION,
    QUICK_STOP_OPTION_CODE,
    SOFTWARE_POSITION_LIMIT,
)
from protocols.units import DriveUnits, RatedTorqueUnit, VelocityScale

SdoWrite = tuple[int, int, int]
"""(index, sub-index, value) of one configuration write."""


class Feedback(enum.Enum):
    """Actual values a drive can send every SYNC besides its statusword and position (TPDO2),
    mapped only for a run that reads them, so the cycle leaves the bus its headroom."""

    VELOCITY = "velocity actual"
    TORQUE = "torque actual"


ALL_FEEDBACK = frozenset(Feedback)


@dataclass(frozen=True)
class DriveConfig(NodeConfig):
    """Drive settings written at configuration (motor shaft, SI).

    profile_velocity_rad_s: PPM speed (None: the velocity limit); profile acceleration and
    deceleration, quick-stop deceleration in rad/s^2; following_error_window_rad (None: keep
    the device's); device_limit_margin_rad: how far outside the safety range the drive's own
    software limits 0x607D sit; state_timeout_s: longest wait for a CiA 402 state or mode;
    halt_timeout_s: longest wait for a quick stop to come to rest in `safe_stop`;
    feedback: the actual values besides statusword and position the drive sends every SYNC;
    abort_connection_option (0x6007) and quick_stop_option (0x605A): what the drive does by
    itself when its master is lost (3: quick stop) and how a quick stop ends (2: on the
    quick-stop ramp, then SWITCH ON DISABLED).
    """

    profile_velocity_rad_s: float | None = None
    profile_acceleration_rad_s2: float = 1000.0
    profile_deceleration_rad_s2: float = 1000.0
    quick_stop_deceleration_rad_s2: float = 5000.0
    following_error_window_rad: float | None = None
    device_limit_margin_rad: float = 0.1
    state_timeout_s: float = 0.5
    halt_timeout_s: float = 0.5
    feedback: frozenset[Feedback] = ALL_FEEDBACK
    abort_connection_option: int = 3
    quick_stop_option: int = 2


def configuration_writes(config: DriveConfig, limits: DriveLimits, units: DriveUnits,
                         velocity: VelocityScale, rated_torque_unit: RatedTorqueUnit
                         ) -> list[SdoWrite]:
    """The CiA 402 configuration writes of a drive with `config` and `limits`, in `units`,
    velocities in `velocity`, 0x6076 in `rated_torque_unit`."""
    low_rad, high_rad = limits.position_rad
    margin = config.device_limit_margin_rad
    profile_rad_s = config.profile_velocity_rad_s or limits.velocity_rad_s
    writes = [
        (MOTOR_RATED_TORQUE, 0, units.rated_torque_value(rated_torque_unit)),
        (SOFTWARE_POSITION_LIMIT, 1,
         units.rad_to_increments(low_rad - margin, SOFTWARE_POSITION_LIMIT)),
        (SOFTWARE_POSITION_LIMIT, 2,
         units.rad_to_increments(high_rad + margin, SOFTWARE_POSITION_LIMIT)),
        (MAX_PROFILE_VELOCITY, 0, velocity.to_device(limits.velocity_rad_s,
                                                     MAX_PROFILE_VELOCITY)),
        (PROFILE_VELOCITY, 0, velocity.to_device(profile_rad_s, PROFILE_VELOCITY)),
        (PROFILE_ACCELERATION, 0, velocity.acceleration_to_device(
            config.profile_acceleration_rad_s2, PROFILE_ACCELERATION)),
        (PROFILE_DECELERATION, 0, velocity.acceleration_to_device(
            config.profile_deceleration_rad_s2, PROFILE_DECELERATION)),
        (QUICK_STOP_DECELERATION, 0, velocity.acceleration_to_device(
            config.quick_stop_deceleration_rad_s2, QUICK_STOP_DECELERATION)),
        (MAX_TORQUE, 0, units.nm_to_permille(limits.torque_nm, MAX_TORQUE)),
        (ABORT_CONNECTION_OPTION_CODE, 0, config.abort_connection_option),
        (QUICK_STOP_OPTION_CODE, 0, config.quick_stop_option),
    ]
    if config.following_error_window_rad is not None:
        writes.append((FOLLOWING_ERROR_WINDOW, 0, units.rad_to_increments(
            config.following_error_window_rad, FOLLOWING_ERROR_WINDOW)))
    return writes
