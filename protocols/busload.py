"""CAN bus load per communication cycle, with worst-case bit stuffing (classical CAN).

Bits of a data frame with n data bytes, including the 3-bit intermission:
  base (11-bit id):     47 + 8n  plus stuff bits floor((34 + 8n - 1) / 4)
  extended (29-bit id): 67 + 8n  plus stuff bits floor((54 + 8n - 1) / 4)
34 (54) + 8n bits, SOF to CRC, are subject to stuffing; at worst one stuff bit follows the
first 5 and then every 4 further bits. An 8-byte base frame takes 111 + 24 = 135 bits.
"""

from collections.abc import Sequence

from protocols.errors import RunAbortedError

WARN_LOAD = 0.70  # fraction of the bus above which a schedule is flagged


class BusOverload(RunAbortedError):  # noqa: N818 (the name the interface spec gives)
    """A cyclic schedule needs more bits per cycle than the bus carries."""


def frame_bits(dlc: int, extended: bool = False, worst_case_stuffing: bool = True) -> int:
    """Bits on the wire for one data frame of `dlc` (0..8) bytes, intermission included."""
    if not 0 <= dlc <= 8:
        raise ValueError(f"classical CAN frame carries 0..8 bytes, got {dlc}")
    stuffed = (54 if extended else 34) + 8 * dlc
    fixed = stuffed + 13  # CRC delimiter, ACK slot and delimiter, EOF 7, intermission 3
    return fixed + ((stuffed - 1) // 4 if worst_case_stuffing else 0)


def cycle_load(frames_dlc: Sequence[int], cycle_period_s: float,
               bitrate: int = 1_000_000) -> float:
    """Fraction of the bus that base frames of the given DLCs take once per cycle."""
    if cycle_period_s <= 0 or bitrate <= 0:
        raise ValueError("cycle period and bitrate must be positive")
    return sum(frame_bits(dlc) for dlc in frames_dlc) / (bitrate * cycle_period_s)


def check_schedule(frames_dlc: Sequence[int], cycle_period_s: float,
                   bitrate: int = 1_000_000) -> bool:
    """True (warn) when the schedule loads the bus above 70 %; BusOverload above 100 %."""
    load = cycle_load(frames_dlc, cycle_period_s, bitrate)
    if load > 1.0:
        raise BusOverload(f"bus load {load:.1%}: {len(frames_dlc)} frames per "
                          f"{cycle_period_s * 1e3:g} ms exceed {bitrate / 1e3:g} kbit/s")
    return load > WARN_LOAD
