"""CiA 301 predefined connection set: COB-IDs of every service for 11-bit identifiers."""

NMT = 0x000
SYNC = 0x080
EMCY_BASE = 0x080
TIME = 0x100
TPDO_BASE = (0x180, 0x280, 0x380, 0x480)
RPDO_BASE = (0x200, 0x300, 0x400, 0x500)
SDO_TX_BASE = 0x580  # server -> client: responses from the node
SDO_RX_BASE = 0x600  # client -> server: requests to the node
HEARTBEAT_BASE = 0x700

MAX_NODE_ID = 127

_FUNCTIONS: dict[int, str] = {
    EMCY_BASE: "EMCY",
    **{base: f"TPDO{n}" for n, base in enumerate(TPDO_BASE, start=1)},
    **{base: f"RPDO{n}" for n, base in enumerate(RPDO_BASE, start=1)},
    SDO_TX_BASE: "SDO_TX",
    SDO_RX_BASE: "SDO_RX",
    HEARTBEAT_BASE: "HEARTBEAT",
}
_BROADCAST: dict[int, str] = {NMT: "NMT", SYNC: "SYNC", TIME: "TIME"}


def check_node_id(node_id: int) -> int:
    """Return `node_id` if it is a valid CANopen node-ID (1..127), else raise ValueError."""
    if not 1 <= node_id <= MAX_NODE_ID:
        raise ValueError(f"node-ID {node_id} outside 1..{MAX_NODE_ID}")
    return node_id


def _pdo_cob_id(bases: tuple[int, ...], kind: str, n: int, node_id: int) -> int:
    if not 1 <= n <= len(bases):
        raise ValueError(f"{kind} number {n} outside 1..{len(bases)}")
    return bases[n - 1] + check_node_id(node_id)


def tpdo_cob_id(n: int, node_id: int) -> int:
    """COB-ID of TPDO `n` (1..4) of node `node_id` in the predefined connection set."""
    return _pdo_cob_id(TPDO_BASE, "TPDO", n, node_id)


def rpdo_cob_id(n: int, node_id: int) -> int:
    """COB-ID of RPDO `n` (1..4) of node `node_id` in the predefined connection set."""
    return _pdo_cob_id(RPDO_BASE, "RPDO", n, node_id)


def emcy_cob_id(node_id: int) -> int:
    """COB-ID of the emergency messages of node `node_id`."""
    return EMCY_BASE + check_node_id(node_id)


def sdo_tx_cob_id(node_id: int) -> int:
    """COB-ID of the SDO responses (server -> client) of node `node_id`."""
    return SDO_TX_BASE + check_node_id(node_id)


def sdo_rx_cob_id(node_id: int) -> int:
    """COB-ID of the SDO requests (client -> server) to node `node_id`."""
    return SDO_RX_BASE + check_node_id(node_id)


def heartbeat_cob_id(node_id: int) -> int:
    """COB-ID of the heartbeat and boot-up messages of node `node_id`."""
    return HEARTBEAT_BASE + check_node_id(node_id)


def split_cob_id(cob_id: int) -> tuple[str, int]:
    """Classify an 11-bit COB-ID: (function name, node-ID), node-ID 0 for broadcasts.

    Function names: NMT, SYNC, TIME, EMCY, TPDO1..4, RPDO1..4, SDO_TX, SDO_RX, HEARTBEAT;
    identifiers outside the predefined connection set give ("UNKNOWN", 0).
    """
    if not 0 <= cob_id <= 0x7FF:
        raise ValueError(f"COB-ID 0x{cob_id:X} is not an 11-bit identifier")
    if cob_id in _BROADCAST:
        return _BROADCAST[cob_id], 0
    node_id = cob_id & 0x7F
    function = _FUNCTIONS.get(cob_id & 0x780)
    if function is None or node_id == 0:
        return "UNKNOWN", 0
    return function, node_id
