"""The node-kind registry: one entry per kind, and a second drive vendor (a plain CiA 402
drive, docs/architecture.md's walkthrough) on a bench beside an EPOS4."""

from __future__ import annotations

import io
import json
import typing

import can
import pytest

from bench.node_kinds import NODE_KINDS, build_nodes
from bench.session import RunRequest, load_config, run_procedure
from drivers.network import MasterNetwork
from procedures.base import NodeRole
from procedures.registry import PROCEDURES, get_procedure
from protocols.objects import MOTOR_RATED_TORQUE
from protocols.sdo import SdoKind, decode_sdo

PLAIN_DRIVE = ("nodes.motor2={kind='cia402', node_id=2, increments_per_rev=4096, "
               "rated_torque_nm=0.5, max_velocity_rad_s=500.0, max_torque_nm=0.5}")


def test_every_kind_names_itself_and_brings_a_driver_and_a_simulated_device() -> None:
    for name, kind in NODE_KINDS.items():
        assert typing.get_args(kind.model.model_fields["kind"].annotation) == (name,)
        assert callable(kind.driver) and callable(kind.device) and kind.roles
    drives = {name for name, kind in NODE_KINDS.items() if kind.is_drive}
    assert drives == {"epos4", "cia402", "slider"}
    assert NodeRole.SLIDER in NODE_KINDS["slider"].roles


def _rated_torque_downloads(trace: str, node_id: int) -> list[int]:
    """Values of the SDO downloads of 0x6076 to `node_id` in a trace."""
    values = []
    for msg in can.LogReader(trace):
        if msg.arbitration_id == 0x600 + node_id and msg.dlc == 8:
            frame = decode_sdo(bytes(msg.data), is_request=True)
            if frame.kind is SdoKind.INITIATE_DOWNLOAD_EXPEDITED and \
                    frame.index == MOTOR_RATED_TORQUE:
                values.append(int.from_bytes(frame.payload[:4], "little"))
    return values


def test_a_plain_cia402_drive_runs_drive_check_beside_an_epos4(tmp_path) -> None:
    record, folder = run_procedure(
        RunRequest("drive-check", sets=(PLAIN_DRIVE,), out_dir=tmp_path),
        stdin=io.StringIO(), stderr=io.StringIO())
    assert record.outcome.value == "PASS", record.reason
    results = json.loads((folder.path / "results.json").read_text())
    assert results["measurements"]["drives_enabled"]["value"] == 2
    assert results["measurements"]["max_following_error_rad"]["value"] < 0.05
    assert set(results["fits"]) == {"motor1_cst_velocity_ramp", "motor2_cst_velocity_ramp"}
    trace = str(folder.path / "trace.asc")
    assert _rated_torque_downloads(trace, 2) == [500]        # mN m, as CiA 402 says
    assert _rated_torque_downloads(trace, 1) == [500_000]    # micro-N m on the EPOS4


@pytest.mark.parametrize("procedure", sorted(PROCEDURES))
def test_every_shipped_bench_runs_its_procedures_below_70_percent_bus_load(
        procedure: str, bus_pair) -> None:
    """Headroom for SDO, EMCY and retries: the frames a procedure's run exchanges every cycle
    on its shipped bench (what its drives map for the procedure) take < 70 % of the bus."""
    entry = get_procedure(procedure)
    procedure_cls = entry.load()
    _, config = load_config(entry.default_bench, None, (), None, procedure_cls.parameters)
    nodes = build_nodes(MasterNetwork(bus_pair[0]), config, procedure_cls.drive_feedback)
    warnings = io.StringIO()
    load = nodes.check_bus_load(config.bench.cycle_period_s, config.bench.bitrate, warnings)
    assert load["load_fraction"] < 0.70 and not load["warning"], load
    assert warnings.getvalue() == ""
