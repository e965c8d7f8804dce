"""One-line messages of the typed errors."""

from __future__ import annotations

import pytest

from drivers.errors import (
    BusTimeout,
    CanopenError,
    DeviceFaultError,
    HeartbeatLostError,
    HomingError,
    NodeMissingError,
    SafetyLimitError,
    SdoAbortError,
)


@pytest.mark.parametrize(("error", "message"), [
    (SdoAbortError(2, 0x6071, 0, 0x06020000),
     "node 2: SDO abort 0x06020000 (object does not exist) at 0x6071:00"),
    (SdoAbortError(2, 0x6071, 0, 0x06090031, "2500 above the OD maximum 2000, not sent"),
     "node 2: SDO abort 0x06090031 (value of parameter written too high) at 0x6071:00, "
     "aborted by the master: 2500 above the OD maximum 2000, not sent"),
    (NodeMissingError(3, 2.0),
     "node 3 missing: no boot-up, heartbeat or SDO answer within 2 s"),
    (BusTimeout("node 1 to answer", 0.5), "timed out after 0.5 s waiting for node 1 to answer"),
    (HeartbeatLostError(4, 1.25, 0.35),
     "node 4: heartbeat lost (last seen at 1.250 s, timeout 0.35 s)"),
    (DeviceFaultError(1, 0x8611, "Following error"), "node 1: device fault 0x8611 "
                                                      "(Following error)"),
    (HomingError(1, 0x2437), "node 1: homing error (statusword 0x2437)"),
    (SafetyLimitError("target torque", 0.75, 0.5, "N m"),
     "target torque 0.75 N m exceeds the safety limit ±0.5 N m; command refused before the bus"),
    (SafetyLimitError("slider position", 12.0, (40.0, 320.0), "mm"),
     "slider position 12 mm exceeds the safety limit [40, 320] mm; command refused before the "
     "bus"),
])
def test_messages(error, message):
    assert isinstance(error, CanopenError)
    assert str(error) == message
    assert "\n" not in str(error)
