"""COB-IDs of the predefined connection set."""

import pytest
from hypothesis import given
from hypothesis import strategies as st

from protocols import cobid


def test_pdo_cob_ids_follow_the_predefined_connection_set() -> None:
    assert [cobid.tpdo_cob_id(n, 5) for n in range(1, 5)] == [0x185, 0x285, 0x385, 0x485]
    assert [cobid.rpdo_cob_id(n, 5) for n in range(1, 5)] == [0x205, 0x305, 0x405, 0x505]


def test_service_cob_ids() -> None:
    assert cobid.emcy_cob_id(2) == 0x082
    assert cobid.sdo_tx_cob_id(2) == 0x582
    assert cobid.sdo_rx_cob_id(2) == 0x602
    assert cobid.heartbeat_cob_id(127) == 0x77F


@pytest.mark.parametrize("node_id", [0, 128, -1])
def test_invalid_node_id_is_refused(node_id: int) -> None:
    with pytest.raises(ValueError, match="node-ID"):
        cobid.tpdo_cob_id(1, node_id)


@pytest.mark.parametrize("n", [0, 5])
def test_invalid_pdo_number_is_refused(n: int) -> None:
    with pytest.raises(ValueError, match="RPDO number"):
        cobid.rpdo_cob_id(n, 1)


@pytest.mark.parametrize(
    ("cob_id", "expected"),
    [
        (0x000, ("NMT", 0)),
        (0x080, ("SYNC", 0)),
        (0x100, ("TIME", 0)),
        (0x081, ("EMCY", 1)),
        (0x1A0, ("TPDO1", 0x20)),
        (0x4FF, ("TPDO4", 127)),
        (0x203, ("RPDO1", 3)),
        (0x581, ("SDO_TX", 1)),
        (0x601, ("SDO_RX", 1)),
        (0x77F, ("HEARTBEAT", 127)),
        (0x180, ("UNKNOWN", 0)),
        (0x7E5, ("UNKNOWN", 0)),
    ],
)
def test_split_cob_id(cob_id: int, expected: tuple[str, int]) -> None:
    assert cobid.split_cob_id(cob_id) == expected


def test_split_cob_id_refuses_extended_identifiers() -> None:
    with pytest.raises(ValueError, match="11-bit"):
        cobid.split_cob_id(0x800)


@given(st.integers(1, 4), st.integers(1, 127))
def test_split_inverts_the_pdo_helpers(n: int, node_id: int) -> None:
    assert cobid.split_cob_id(cobid.tpdo_cob_id(n, node_id)) == (f"TPDO{n}", node_id)
    assert cobid.split_cob_id(cobid.rpdo_cob_id(n, node_id)) == (f"RPDO{n}", node_id)
