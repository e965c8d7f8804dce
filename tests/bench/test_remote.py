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

import pytest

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


def test_sim_and_two_runs_in_a_row_in_other_processes(remote_bus: str, tmp_path: Path) -> None:
    """The second run finds the drive where the first left it (and the simulated drive
    powered up away from zero): it starts from there."""
    sim = subprocess.Popen(bench("sim", "single-drive", "--bus", remote_bus, "--set",
                                 "plant.power_on_position_rad=12.5"), cwd=ROOT,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        ready = sim.stdout.readline()
        assert ready.startswith("bench sim single-drive: serving on"), sim.stderr.read()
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
