"""CiA 301 emergency (EMCY) frames, error register bits and the EPOS4 error codes.

Error names and ranges follow the EPOS4 firmware specification's error code table.
"""

import struct
from dataclasses import dataclass
from enum import IntFlag

NO_ERROR = 0x0000
GENERIC_ERROR = 0x1000
"""The EMCY code of an error nothing more specific names (a plant limit, a fault injected)."""
VENDOR_SIZE = 5  # manufacturer-specific bytes 3..7

_FRAME = struct.Struct("<HB5s")


class ErrorRegister(IntFlag):
    """0x1001 error register bits, as sent in byte 2 of every EMCY frame."""

    GENERIC = 0x01
    CURRENT = 0x02
    VOLTAGE = 0x04
    TEMPERATURE = 0x08
    COMMUNICATION = 0x10
    DEVICE_PROFILE = 0x20
    MOTION = 0x80  # manufacturer specific: EPOS4 motion error


@dataclass(frozen=True, slots=True)
class Emcy:
    """A decoded EMCY frame; `vendor` is the 5 manufacturer-specific bytes as sent."""

    error_code: int
    error_register: int
    vendor: bytes = bytes(VENDOR_SIZE)

    @property
    def name(self) -> str:
        """EPOS4 name of the error code."""
        return error_name(self.error_code)


def encode_emcy(error_code: int, error_register: int, vendor: bytes = b"") -> bytes:
    """8-byte EMCY frame; `vendor` (up to 5 bytes) is zero padded."""
    if len(vendor) > VENDOR_SIZE:
        raise ValueError(f"EMCY vendor field holds 5 bytes, got {len(vendor)}")
    if not (0 <= error_code <= 0xFFFF and 0 <= error_register <= 0xFF):
        raise ValueError(f"EMCY code 0x{error_code:X} / register 0x{error_register:X} too wide")
    return _FRAME.pack(error_code, error_register, vendor)


def decode_emcy(data: bytes) -> Emcy:
    """Decode an 8-byte EMCY frame."""
    if len(data) != _FRAME.size:
        raise ValueError(f"EMCY frame must be 8 bytes, got {len(data)}")
    return Emcy(*_FRAME.unpack(data))


EPOS4_ERROR_NAMES: dict[int, str] = {
    0x0000: "No error",
    0x1000: "Generic error",
    0x1090: "Firmware incompatibility error",
    0x2310: "Overcurrent error",
    0x2320: "Power stage protection error",
    0x3210: "Overvoltage error",
    0x3220: "Undervoltage error",
    0x4210: "Thermal overload error",
    0x4380: "Thermal motor overload error",
    0x5113: "Logic supply voltage too low error",
    0x5280: "Hardware defect error",
    0x5281: "Hardware incompatibility error",
    0x6080: "Sign of life error",
    0x6081: "Extension 1 watchdog error",
    0x6320: "Software parameter error",
    0x6380: "Persistent parameter corrupt error",
    0x7320: "Position sensor error",
    0x7380: "Position sensor breach error",
    0x7381: "Position sensor resolution error",
    0x7382: "Position sensor index error",
    0x7388: "Hall sensor error",
    0x7389: "Hall sensor not found error",
    0x738A: "Hall angle detection error",
    0x738C: "SSI sensor error",
    0x738D: "SSI sensor frame error",
    0x7390: "Missing main sensor error",
    0x7391: "Missing commutation sensor error",
    0x7392: "Main sensor direction error",
    0x8110: "CAN overrun error (object lost)",
    0x8111: "CAN overrun error",
    0x8120: "CAN passive mode error",
    0x8130: "CAN heartbeat error",
    0x8150: "CAN PDO COB-ID collision",
    0x8180: "EtherCAT communication error",
    0x8181: "EtherCAT initialization error",
    0x8182: "EtherCAT Rx queue overflow",
    0x8183: "EtherCAT communication error (internal)",
    0x8184: "EtherCAT communication cycle time error",
    0x81FD: "CAN bus turned off",
    0x81FE: "CAN Rx queue overflow",
    0x81FF: "CAN Tx queue overflow",
    0x8210: "CAN PDO length error",
    0x8250: "RPDO timeout",
    0x8280: "EtherCAT PDO communication error",
    0x8281: "EtherCAT SDO communication error",
    0x8611: "Following error",
    0x8A80: "Negative limit switch error",
    0x8A81: "Positive limit switch error",
    0x8A82: "Software position limit error",
    0x8A88: "STO error",
    0xFF01: "System overloaded error",
    0xFF02: "Watchdog error",
    0xFF0B: "System peak overloaded error",
    0xFF10: "Controller gain error",
    0xFF11: "Auto tuning identification error",
    0xFF12: "Auto tuning current limit error",
    0xFF13: "Auto tuning identification current error",
    0xFF14: "Auto tuning data sampling error",
    0xFF15: "Auto tuning sample mismatch error",
    0xFF16: "Auto tuning parameter error",
    0xFF17: "Auto tuning amplitude mismatch error",
    0xFF18: "Auto tuning period length error",
    0xFF19: "Auto tuning timeout error",
    0xFF20: "Auto tuning standstill error",
    0xFF21: "Auto tuning torque invalid error",
}

# Codes the EPOS4 table lists as ranges: (first, last, name).
_RANGES = (
    (0x1080, 0x1088, "Generic initialization error"),
    (0x5480, 0x5483, "Hardware error"),
    (0x6180, 0x61F0, "Internal software error"),
)

# Error register class bits by error code: (first, last, bits), first match wins.
_REGISTER_CLASSES = (
    (0x2000, 0x2FFF, ErrorRegister.CURRENT),
    (0x3000, 0x3FFF, ErrorRegister.VOLTAGE),
    (0x5113, 0x5113, ErrorRegister.VOLTAGE),
    (0x4000, 0x4FFF, ErrorRegister.TEMPERATURE),
    (0x7300, 0x73FF, ErrorRegister.DEVICE_PROFILE),
    (0x8100, 0x82FF, ErrorRegister.COMMUNICATION),
    (0x8600, 0x8A87, ErrorRegister.MOTION),
    (0xFF10, 0xFF2F, ErrorRegister.DEVICE_PROFILE),
)


def error_name(code: int) -> str:
    """EPOS4 name of an EMCY / 0x603F error code, "unknown error 0x...." when not listed."""
    name = EPOS4_ERROR_NAMES.get(code)
    if name is not None:
        return name
    for first, last, range_name in _RANGES:
        if first <= code <= last:
            return range_name
    return f"unknown error 0x{code:04X}"


def error_register_for(code: int) -> int:
    """Error register an EMCY with `code` carries: GENERIC plus the error's class bit."""
    if code == NO_ERROR:
        return 0
    for first, last, bits in _REGISTER_CLASSES:
        if first <= code <= last:
            return ErrorRegister.GENERIC | bits
    return ErrorRegister.GENERIC
