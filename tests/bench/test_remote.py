"""`bench sim` and `bench run` in two processes over the python-can-remote bridge on loopback.

The test starts the bridge itself on a free port (each websocket client gets its own bus on
one virtual channel), then the simulated bench, then the run, and stops all three with
bounded timeouts.
"""

import json
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import can
import pytest

from protocols.cia402 import State, state_from_statusword

ROOT = Path(__file__).resolve().parents[2]
TIMEOUT_S = 30.0


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def wait_for_port(port: int, process: subprocess.Popen) -> None:
    deadline = time.monotonic() + TIMEOUT_S
    while time.monotonic() < deadline and process.poll() is None:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=0.2).close()
            return
        except OSError:
            time.sleep(0.05)
    raise AssertionError(f"python-can-remote server did not listen on port {port}")


def stop(process: subprocess.Popen, signum: int) -> None:
    if process.poll() is None:
        process.send_signal(signum)
        try:
            process.wait(timeout=5)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait(timeout=5)


@pytest.fixture
def remote_bus() -> Iterator[str]:
    port = free_port()
    server = subprocess.Popen([sys.executable, "-m", "can_remote", "-i", "virtual", "-c",
                               f"stiffbench-{port}", "-H", "127.0.0.1", "-p", str(port)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        wait_for_port(port, server)
        yield f"remote:ws://127.0.0.1:{port}/"
    finally:
        stop(server, signal.SIGTERM)


def bench(*args: str) -> list[str]:
    return [sys.executable, "-m", "bench.cli", *args]


def start_sim(remote_bus: str, *sets: str) -> subprocess.Popen:
    """`bench sim single-drive` on `remote_bus` with `--set`s, once it says it is serving
    (stopped, and the test failed with its stderr, when it does not)."""
    sim = subprocess.Popen(bench("sim", "single-drive", "--bus", remote_bus,
                                 *(arg for s in sets for arg in ("--set", s))),
                           cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert sim.stdout is not None and sim.stderr is not None
    if not sim.stdout.readline().startswith("bench sim single-drive: serving on"):
        stop(sim, signal.SIGKILL)
        pytest.fail(f"bench sim did not serve: {sim.stderr.read()}")
    return sim


def test_sim_and_two_runs_in_a_row_in_other_processes(remote_bus: str, tmp_path: Path) -> None:
    """The second run finds the drive where the first left it (and the simulated drive
    powered up away from zero): it starts from there."""
    sim = start_sim(remote_bus, "plant.power_on_position_rad=12.5")
    try:
        for _ in range(2):
            run = subprocess.run(bench("run", "drive-check", "--bus", remote_bus, "--out",
                                       str(tmp_path)), cwd=ROOT, capture_output=True,
                                 text=True, timeout=TIMEOUT_S, check=False)
            assert run.returncode == 0, run.stderr
            folder = Path(run.stdout.split()[-1])
            results = json.loads((folder / "results.json").read_text())
            assert results["outcome"] == "PASS" and results["bus"] == remote_bus
            assert results["simulated"] is False and "sim_truth" not in results
    finally:
        stop(sim, signal.SIGINT)
    assert sim.returncode == 0, sim.stderr.read()


def sdo_read(bus: can.BusABC, node_id: int, index: int, sub: int = 0) -> int:
    """An expedited SDO upload by a bystander on the bus (e.g. a tester with a CAN tool)."""
    bus.send(can.Message(arbitration_id=0x600 + node_id, is_extended_id=False,
                         data=bytes((0x40, index & 0xFF, index >> 8, sub, 0, 0, 0, 0))))
    deadline = time.monotonic() + 2.0
    while time.monotonic() < deadline:
        msg = bus.recv(0.1)
        if msg is not None and msg.arbitration_id == 0x580 + node_id and msg.data[0] & 0xE0 \
                == 0x40 and bytes(msg.data[1:4]) == bytes((index & 0xFF, index >> 8, sub)):
            return int.from_bytes(msg.data[4:8], "little", signed=True)
    raise AssertionError(f"node {node_id} did not answer the SDO read of 0x{index:04X}")


def wait_for_syncs(bus: can.BusABC, count: int) -> None:
    """Wait until `count` SYNC frames went by."""
    deadline, seen = time.monotonic() + TIMEOUT_S, 0
    while seen < count:
        assert time.monotonic() < deadline, f"only {seen} SYNCs seen"
        msg = bus.recv(0.1)
        seen += msg is not None and msg.arbitration_id == 0x080


def test_a_killed_master_leaves_the_drive_to_stop_by_its_heartbeat_consumer(
        remote_bus: str, tmp_path: Path) -> None:
    sim = start_sim(remote_bus)
    tester = can.Bus(interface="remote", channel=remote_bus.removeprefix("remote:"))
    try:
        run = subprocess.Popen(bench("run", "drive-check", "--bus", remote_bus, "--out",
                                     str(tmp_path), "--set", "procedure.csp_move_s=10",
                                     "--set", "procedure.csp_move_rad=30"),
                               cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        wait_for_syncs(tester, 500)  # well into the CSP move
        run.kill()
        run.wait(timeout=5)
        time.sleep(2.5)  # the bench sim runs on after 1 s without SYNC; consumer 0.15 s
        state = state_from_statusword(sdo_read(tester, 1, 0x6041) & 0xFFFF)
        assert state is State.SWITCH_ON_DISABLED
        assert abs(sdo_read(tester, 1, 0x606C)) < 10  # rpm: braked, not coasting
        assert sdo_read(tester, 1, 0x1003, 1) & 0xFFFF == 0x8130  # the heartbeat error
    finally:
        tester.shutdown()
        stop(sim, signal.SIGINT)
    assert sim.returncode == 0, sim.stderr.read()


def test_the_remote_server_dying_mid_run_aborts_it_cleanly_naming_the_bus(tmp_path: Path) -> None:
    port = free_port()
    server = subprocess.Popen([sys.executable, "-m", "can_remote", "-i", "virtual", "-c",
                               f"stiffbench-{port}", "-H", "127.0.0.1", "-p", str(port)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    remote_bus = f"remote:ws://127.0.0.1:{port}/"
    sim = None
    try:
        wait_for_port(port, server)
        sim = start_sim(remote_bus)
        tester = can.Bus(interface="remote", channel=remote_bus.removeprefix("remote:"))
        run = subprocess.Popen(bench("run", "drive-check", "--bus", remote_bus, "--out",
                                     str(tmp_path), "--set", "procedure.csp_move_s=10"),
                               cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)
        try:
            wait_for_syncs(tester, 300)
        finally:
            tester.shutdown()
        server.kill()
        stdout, stderr = run.communicate(timeout=TIMEOUT_S)
    finally:
        stop(server, signal.SIGTERM)
        if sim is not None:
            stop(sim, signal.SIGKILL)
    assert run.returncode == 3, stderr
    assert stderr.startswith(f"bench: aborted: bus {remote_bus}: ") and stderr.count("\n") == 1
    results = json.loads((Path(stdout.split()[-1]) / "results.json").read_text())
    assert results["outcome"] == "ABORTED" and results["reason"].startswith(f"bus {remote_bus}")


def test_the_sim_process_killed_mid_run_aborts_it_naming_the_node(remote_bus: str,
                                                                  tmp_path: Path) -> None:
    """The devices vanish with their process: the master notices in the next cycle (the
    TPDOs of node 1 do not come) and ends ABORTED with a one-line reason and its records."""
    sim = start_sim(remote_bus)
    tester = can.Bus(interface="remote", channel=remote_bus.removeprefix("remote:"))
    try:
        run = subprocess.Popen(bench("run", "drive-check", "--bus", remote_bus, "--out",
                                     str(tmp_path), "--set", "procedure.csp_move_s=10"),
                               cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)
        wait_for_syncs(tester, 300)
        sim.kill()
        stdout, stderr = run.communicate(timeout=TIMEOUT_S)
    finally:
        tester.shutdown()
        stop(sim, signal.SIGKILL)
    assert run.returncode == 3, stderr
    assert stderr.startswith("bench: aborted: ") and "node 1" in stderr
    assert stderr.count("\n") == 1 and "Traceback" not in stderr
    results = json.loads((Path(stdout.split()[-1]) / "results.json").read_text())
    assert results["outcome"] == "ABORTED" and "node 1" in results["reason"]
