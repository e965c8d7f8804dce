"""Device kind names -> driver classes, so a bench's node list picks drivers by string."""

from __future__ import annotations

from drivers.canopen_node import CanopenNode
from drivers.encoder import Encoder
from drivers.epos import EposDrive
from drivers.force_sensor import ForceSensor
from drivers.slider import SliderAxis

DRIVER_CLASSES: dict[str, type[CanopenNode]] = {
    "epos4": EposDrive,
    "slider": SliderAxis,
    "encoder": Encoder,
    "force_sensor": ForceSensor,
}


def driver_class(kind: str) -> type[CanopenNode]:
    """The driver class of device kind `kind`; ValueError naming the known kinds otherwise."""
    try:
        return DRIVER_CLASSES[kind]
    except KeyError:
        raise ValueError(f"unknown device kind {kind!r}; known: "
                         f"{', '.join(sorted(DRIVER_CLASSES))}") from None
