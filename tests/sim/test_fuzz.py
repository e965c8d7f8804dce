"""100,000 random and semi-valid frames at the simulated devices (two drives of both kinds, an
encoder): no exception escapes, every SDO answer is protocol-correct, and every device still
answers afterwards. Frames go straight to SimBench.handle through a bus that only collects
what the devices send, so the run takes seconds."""

from __future__ import annotations

import random

import can

from protocols import sdo
from protocols.nmt import NmtCommand, encode_nmt
from protocols.objects import DEVICE_TYPE
from protocols.sdo import SdoKind
from sim.cia402.drive import VirtualCia402Drive
from sim.epos.drive import VirtualEpos4
from sim.plants.free_motor import FreeMotorParams, FreeMotorPlant
from sim.sensors import EncoderNode
from sim.simbench import SimBench

FRAMES = 100_000
NODES = (1, 2, 5)
FUNCTIONS = (0x180, 0x200, 0x280, 0x300, 0x380, 0x400, 0x480, 0x500, 0x580, 0x600, 0x700)
OBJECTS = (0x1000, 0x1001, 0x1003, 0x1006, 0x1008, 0x1016, 0x1017, 0x1400, 0x1600, 0x1800,
           0x1A00, 0x6040, 0x6041, 0x6060, 0x6064, 0x607A, 0x6098, 0x6004, 0x2000, 0x5FFF)
"""Indexes semi-valid SDO requests address: the devices' own, and some they do not have."""
REQUEST_COMMANDS = (0x20, 0x21, 0x22, 0x23, 0x27, 0x2B, 0x2F, 0x40, 0x60, 0x70, 0x00, 0x10,
                    0x80, 0xA0, 0xC0, 0xE0)


class CollectingBus:
    """What SimBench needs of a bus: `send` keeps (COB-ID, data), `recv` has nothing."""

    channel_info = "fuzz"

    def __init__(self) -> None:
        self.sent: list[tuple[int, bytes]] = []

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self.sent.append((msg.arbitration_id, bytes(msg.data)))

    def recv(self, timeout: float | None = None) -> None:
        return None


def semi_valid_sdo(rng: random.Random) -> bytes:
    """An SDO request with a plausible command byte and multiplexer, random data."""
    index = rng.choice(OBJECTS)
    return bytes((rng.choice(REQUEST_COMMANDS), index & 0xFF, index >> 8,
                  rng.randrange(0, 12))) + rng.randbytes(4)


def random_frame(rng: random.Random) -> tuple[int, bytes]:
    """A frame for the devices: random, a node's own COB-ID with random data, a semi-valid
    SDO request, NMT, or SYNC."""
    choice = rng.random()
    if choice < 0.2:
        return rng.randrange(0x800), rng.randbytes(rng.randrange(9))
    if choice < 0.5:
        return rng.choice(FUNCTIONS) + rng.choice(NODES), rng.randbytes(rng.randrange(9))
    if choice < 0.85:
        return 0x600 + rng.choice(NODES), semi_valid_sdo(rng)
    if choice < 0.88:
        return 0x000, bytes((rng.choice((1, 2, 0x80, 0x81, 0x82, rng.randrange(256))),
                             rng.choice((0, *NODES))))[:rng.randrange(1, 3)]
    return 0x080, b""


def check_sdo_answer(request: bytes, answer: bytes) -> None:
    """A protocol-correct answer: 8 bytes, a response command specifier, and for the answer
    to an initiate request the same index and sub-index (or an abort)."""
    frame = sdo.decode_sdo(answer, is_request=False)
    assert frame.kind is not SdoKind.UNSUPPORTED, answer.hex()
    asked = sdo.decode_sdo(request, is_request=True)
    if frame.kind is SdoKind.ABORT:
        assert frame.abort_code != 0, answer.hex()
    if asked.kind in (SdoKind.INITIATE_UPLOAD, SdoKind.INITIATE_DOWNLOAD_EXPEDITED,
                      SdoKind.INITIATE_DOWNLOAD_SEGMENTED) and frame.kind in (
            SdoKind.ABORT, SdoKind.DOWNLOAD_RESPONSE, SdoKind.UPLOAD_RESPONSE_EXPEDITED,
            SdoKind.UPLOAD_RESPONSE_SEGMENTED):
        assert (frame.index, frame.sub) == (asked.index, asked.sub), (request.hex(), answer.hex())


def test_random_and_semi_valid_frames_never_break_a_device() -> None:
    rng = random.Random(8)
    bus = CollectingBus()
    plant = FreeMotorPlant([FreeMotorParams(), FreeMotorParams()])
    devices = [VirtualEpos4(1, "motor1"), VirtualCia402Drive(2, "motor2"),
               EncoderNode(5, "motor1_angle_rad")]
    sim = SimBench(bus, devices, plant)  # type: ignore[arg-type]
    sim.power_on()
    answers = 0
    for _ in range(FRAMES):
        cob_id, data = random_frame(rng)
        bus.sent.clear()
        sim.handle(can.Message(arbitration_id=cob_id, data=data, is_extended_id=False))
        node = cob_id - 0x600
        replies = [d for c, d in bus.sent if c == 0x580 + node]
        if node in NODES and len(data) == 8:
            assert len(replies) <= 1, (cob_id, data.hex())
            for reply in replies:
                check_sdo_answer(data, reply)
                answers += 1
    assert answers > FRAMES // 10  # most semi-valid requests were answered
    for node in NODES:  # every device still answers once out of STOPPED
        bus.sent.clear()
        sim.handle(can.Message(arbitration_id=0x000, is_extended_id=False,
                               data=encode_nmt(NmtCommand.PRE_OPERATIONAL, node)))
        bus.sent.clear()
        sim.handle(can.Message(arbitration_id=0x600 + node, is_extended_id=False,
                               data=sdo.encode_initiate_upload(DEVICE_TYPE, 0)))
        answered = [sdo.decode_sdo(d, is_request=False).kind for c, d in bus.sent
                    if c == 0x580 + node]
        assert answered == [SdoKind.UPLOAD_RESPONSE_EXPEDITED], node
