"""Driver registry: device kinds picked by name."""

from __future__ import annotations

import pytest

from drivers.encoder import Encoder
from drivers.epos import EposDrive
from drivers.force_sensor import ForceSensor
from drivers.registry import DRIVER_CLASSES, driver_class
from drivers.slider import SliderAxis


def test_every_kind_maps_to_its_driver():
    assert {kind: driver_class(kind) for kind in DRIVER_CLASSES} == {
        "epos4": EposDrive, "slider": SliderAxis, "encoder": Encoder,
        "force_sensor": ForceSensor}


def test_unknown_kind_names_the_known_ones():
    with pytest.raises(ValueError, match="unknown device kind 'epos2'; known: encoder, epos4, "
                                         "force_sensor, slider"):
        driver_class("epos2")
