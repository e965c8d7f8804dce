"""Driver-test fixtures: a minimal lock-step clock over a simulated bench, a sensor plant."""

from __future__ import annotations

import pytest


class Lockstep:
    """A minimal lock-step clock for the tests: SYNC, every expected TPDO, control, RPDOs.

    It also gives the network its time base (simulated seconds = SYNCs x period).
    """

    def __init__(self, network, period_s: float = 1e-3) -> None:
        self.network = network
        self.period_s = period_s
        self.nodes: list = []
        self.expected = 0
        network.now_s = self.time_s

    def time_s(self) -> float:
        return self.network.sync_count * self.period_s

    def add(self, *nodes) -> None:
        """Nodes whose TPDOs every cycle waits for (configured and started)."""
        self.nodes.extend(nodes)
        self.expected = sum(len(node.expected_tpdo_cob_ids) for node in self.nodes)

    def step(self, control=None) -> None:
        """One cycle; `control()` runs between the TPDOs and the RPDOs."""
        self.network.send_sync()
        self.network.wait_fresh(self.expected, 0.2)
        if control is not None:
            control()
        for node in self.nodes:
            send = getattr(node, "send_rpdos", None)
            if send is not None:
                send()

    def run(self, cycles: int, control=None) -> None:
        for _ in range(cycles):
            self.step(control)


@pytest.fixture
def lockstep_bench(bus_pair):
    """Factory: (SimBench, MasterNetwork with idle=sim.poll, Lockstep) for given devices.

    Skips when the simulated bench is not available.
    """
    import sim.simbench as simbench
    from drivers.network import MasterNetwork

    master_bus, sim_bus = bus_pair

    def make(devices, plant, *, on_frame=None, faults=()):
        sim = simbench.SimBench(sim_bus, devices, plant, faults=faults)
        network = MasterNetwork(master_bus, idle=sim.poll, on_frame=on_frame)
        return sim, network, Lockstep(network)

    return make


class SensorPlant:
    """A plant without dynamics for sensor tests: one axis, sensors set by the test (SI)."""

    def __init__(self, **sensors: float) -> None:
        self.axes = ("motor1",)
        self.time_s = 0.0
        self.sensors = dict(sensors)

    def axis_position_rad(self, axis: int) -> float:
        return 0.0

    def axis_velocity_rad_s(self, axis: int) -> float:
        return 0.0

    def step(self, dt_s: float, torques_nm) -> None:
        self.time_s += dt_s

    def read_sensor(self, name: str) -> float:
        return self.sensors[name]

    def operator_action(self, action: str) -> str:
        return action

    def truth(self) -> dict[str, object]:
        return dict(self.sensors)


@pytest.fixture
def sensor_plant() -> type[SensorPlant]:
    return SensorPlant
