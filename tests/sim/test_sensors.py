"""CiA 406 encoder and CiA 404 force sensor nodes: process values and TPDO1 on SYNC."""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence

import pytest

from protocols.nmt import NmtCommand
from sim.plants.free_motor import FreeMotorParams, FreeMotorPlant
from sim.sensors import EncoderNode, ForceSensorNode


class _LoadCell:
    """A plant with one force sensor and nothing else."""

    axes: tuple[str, ...] = ()
    time_s = 0.0
    force_n = 0.0

    def axis_position_rad(self, axis: int) -> float:
        raise IndexError(axis)

    axis_velocity_rad_s = axis_position_rad

    def step(self, dt_s: float, torques_nm: Sequence[float]) -> None:
        self.time_s += dt_s

    def read_sensor(self, name: str) -> float:
        if name != "force_n":
            raise KeyError(name)
        return self.force_n

    def operator_action(self, action: str) -> str:
        return action

    def truth(self) -> dict[str, object]:
        return {}


def _tpdo(raw, cob_id: int) -> bytes:
    (frame,) = [m for m in raw.sync() if m.arbitration_id == cob_id]
    return bytes(frame.data)


def test_encoder_counts_from_power_on_and_wraps_as_unsigned(make_bench):
    plant = FreeMotorPlant([FreeMotorParams()])
    plant.set_state(0, 1.0)
    raw = make_bench([EncoderNode(5, "motor1_angle_rad")], plant)
    raw.nmt(NmtCommand.START)
    assert struct.unpack("<I", _tpdo(raw, 0x185)) == (0,)
    plant.set_state(0, 1.0 + 0.5 * math.pi)
    assert struct.unpack("<I", _tpdo(raw, 0x185)) == (500,)  # a quarter of 2000 counts
    plant.set_state(0, 1.0 - 0.5 * math.pi)
    assert struct.unpack("<I", _tpdo(raw, 0x185)) == (2**32 - 500,)
    raw.nmt(NmtCommand.PRE_OPERATIONAL)
    raw.write(5, 0x6000, 0, 1, 2)  # reversed code sequence
    raw.write(5, 0x6003, 0, 10_000, 4)  # preset: here reads 10000
    plant.set_state(0, 1.0)
    assert raw.read(5, 0x6004) == 10_000 and raw.read(5, 0x6001) == 2000
    raw.sync()
    assert raw.read(5, 0x6004) == 10_000 - 500


def test_signed_encoder_with_its_own_resolution_behind_a_gear(make_bench):
    plant = FreeMotorPlant([FreeMotorParams()])
    raw = make_bench([EncoderNode(6, "motor1_angle_rad", counts_per_rev=4096, gear_ratio=0.5,
                                  signed=True)], plant)
    plant.set_state(0, -2.0 * math.pi)
    raw.nmt(NmtCommand.START)
    assert struct.unpack("<i", _tpdo(raw, 0x186)) == (-2048,)


def test_force_sensor_sends_newtons_as_real32(make_bench):
    cell = _LoadCell()
    raw = make_bench([ForceSensorNode(7)], cell)
    raw.nmt(NmtCommand.START)
    cell.force_n = 12.25
    assert struct.unpack("<f", _tpdo(raw, 0x187)) == (12.25,)
    assert raw.read(7, 0x6131, 1) == 0x00210000  # newton


def test_integer_force_sensor_uses_its_decimal_digits(make_bench):
    cell = _LoadCell()
    raw = make_bench([ForceSensorNode(7, integer=True)], cell)
    cell.force_n = -3.4567
    raw.nmt(NmtCommand.START)
    assert struct.unpack("<i", _tpdo(raw, 0x187)) == (-3457,)  # mN
    raw.nmt(NmtCommand.PRE_OPERATIONAL)
    raw.write(7, 0x6132, 1, 1, 1)
    raw.nmt(NmtCommand.START)
    assert struct.unpack("<i", _tpdo(raw, 0x187)) == (-35,)
    cell.force_n = 1e12
    assert struct.unpack("<i", _tpdo(raw, 0x187)) == (2**31 - 1,)


def test_missing_sensor_is_reported_when_the_bench_is_built(make_bench):
    with pytest.raises(KeyError):
        make_bench([EncoderNode(5, "output_angle_rad")], FreeMotorPlant([FreeMotorParams()]))


def test_event_timer_sends_an_unchanged_tpdo_periodically(make_bench):
    plant = FreeMotorPlant([FreeMotorParams()])
    raw = make_bench([EncoderNode(5, "motor1_angle_rad")], plant)
    raw.write(5, 0x1006, 0, 1000, 4)
    raw.write(5, 0x1800, 2, 255, 1)
    raw.write(5, 0x1800, 5, 5, 2)  # ms
    raw.nmt(NmtCommand.START)
    cycles = [k for k in range(1, 21) if any(m.arbitration_id == 0x185 for m in raw.sync())]
    assert cycles == [5, 10, 15, 20]
