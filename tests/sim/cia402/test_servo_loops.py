"""ServoLoops: current-loop lag, torque limit and integrator anti-windup."""

from __future__ import annotations

import math

import pytest

from sim.cia402.servo_loops import LoopGains, ServoLoops

DT = 1e-4


def test_gains_for_an_inertia():
    gains = LoopGains.for_inertia(2e-5, velocity_bandwidth_hz=50.0)
    omega = 2 * math.pi * 50.0
    assert gains.velocity_kp_nm_s_per_rad == pytest.approx(2e-5 * omega)
    assert gains.velocity_ki_nm_per_rad == pytest.approx(2e-5 * omega * omega / 4)
    assert gains.position_kp_per_s == pytest.approx(omega / 5)


def test_torque_lags_its_demand_and_is_limited():
    loops = ServoLoops(LoopGains(1.0, 1.0, 1.0, current_time_constant_s=1e-3), limit_nm=0.2)
    for _ in range(10):  # one time constant
        loops.torque(DT, 0.1)
    assert loops.torque_nm == pytest.approx(0.1 * (1 - math.exp(-1)), rel=0.05)
    assert not loops.limited
    for _ in range(200):
        loops.torque(DT, 5.0)
    assert loops.torque_nm == pytest.approx(0.2) and loops.limited and loops.demand_nm == 0.2


def test_integrator_does_not_wind_up_while_saturated():
    loops = ServoLoops(LoopGains(10.0, 0.01, 1.0), limit_nm=0.05)
    for _ in range(10_000):  # 1 s stalled against a hard stop, far below the demand
        loops.velocity(DT, 100.0, 0.0)
    assert loops.torque_nm == pytest.approx(0.05)
    loops.velocity(DT, 0.0, 0.0)  # demand gone: the torque falls at once, no stored windup
    assert loops.demand_nm < 0.05
    loops.reset()
    assert loops.torque_nm == 0.0 and loops.demand_nm == 0.0


@pytest.mark.parametrize("demand_nm", [0.05, -0.5, 0.2])
def test_a_cycles_torques_in_one_call_are_those_of_one_call_per_substep(demand_nm) -> None:
    loops = [ServoLoops(LoopGains(1.0, 1.0, 1.0, current_time_constant_s=1e-3), limit_nm=0.2)
             for _ in range(2)]
    for cycle in range(3):
        demand = demand_nm * (cycle + 1)
        one_by_one = [loops[0].torque(DT, demand) for _ in range(10)]
        assert loops[1].torque_steps(DT, demand, 10) == one_by_one
        assert [loops[1].torque_nm, loops[1].demand_nm, loops[1].limited] == [
            loops[0].torque_nm, loops[0].demand_nm, loops[0].limited]
    assert loops[1].limited == (abs(demand_nm) * 3 > 0.2)
