"""Bus-load arithmetic, checked against frame lengths counted by hand.

Base frame, n data bytes: SOF 1, id 11, RTR 1, IDE 1, r0 1, DLC 4, data 8n, CRC 15 (34 + 8n
bits that get stuffed), CRC delimiter 1, ACK 2, EOF 7, intermission 3 (13 bits that do not).
Worst-case stuffing adds floor((34 + 8n - 1) / 4) bits. Extended frames add SRR, 18 id bits
and r1 to the stuffed part: 54 + 8n.
"""

import pytest

from protocols.busload import BusOverload, check_schedule, cycle_load, frame_bits


@pytest.mark.parametrize(
    ("dlc", "extended", "stuffing", "bits"),
    [
        (8, False, True, 135),  # 111 + 24 stuff bits
        (8, False, False, 111),
        (0, False, True, 55),  # SYNC: 47 + 8
        (2, False, True, 75),  # NMT command: 63 + floor(49 / 4) = 12
        (1, False, True, 65),  # heartbeat: 55 + floor(41 / 4) = 10
        (6, False, True, 115),  # 95 + floor(81 / 4) = 20
        (8, True, True, 160),  # 131 + floor(117 / 4) = 29
        (0, True, False, 67),
    ],
)
def test_frame_bits(dlc: int, extended: bool, stuffing: bool, bits: int) -> None:
    assert frame_bits(dlc, extended, stuffing) == bits


def test_frame_bits_refuses_more_than_8_bytes() -> None:
    with pytest.raises(ValueError, match=r"0\.\.8"):
        frame_bits(9)


def test_cycle_load_of_a_two_drive_cst_schedule() -> None:
    # SYNC + per drive TPDO1 (6 B), TPDO2 (6 B), RPDO1 (4 B: 79 + floor(65 / 4) = 95 bits)
    frames = [0] + [6, 6, 4] * 2
    assert sum(frame_bits(d) for d in frames) == 55 + 2 * (115 + 115 + 95)
    assert cycle_load(frames, 0.001) == pytest.approx(0.705)
    assert cycle_load(frames, 0.001, 500_000) == pytest.approx(1.41)


def test_check_schedule_warns_above_70_percent() -> None:
    assert check_schedule([8] * 5, 0.001) is False  # 675 bits: 67.5 %
    assert check_schedule([8] * 6, 0.001) is True  # 810 bits: 81 %


def test_check_schedule_refuses_an_overload() -> None:
    with pytest.raises(BusOverload, match=r"bus load 101\.2%"):
        check_schedule([8] * 15, 0.002)  # 2025 bits in 2000


def test_cycle_load_refuses_nonsense() -> None:
    with pytest.raises(ValueError, match="positive"):
        cycle_load([8], 0.0)
