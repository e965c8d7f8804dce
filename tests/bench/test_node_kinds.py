"""The node-kind registry: one entry per kind, and a second drive vendor (a plain CiA 402
drive, docs/architecture.md's walkthrough) on a bench beside an EPOS4."""

from __future__ import annotations

import io
import json
import typing

import can

from bench.node_kinds import NODE_KINDS
from bench.session import RunRequest, run_procedure
from procedures.base import NodeRole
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
