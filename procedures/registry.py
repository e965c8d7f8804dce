"""Procedures by name, for `bench list` and `bench run NAME`."""

from __future__ import annotations

from procedures.base import Procedure
from procedures.circle_tracking import CircleTracking
from procedures.drive_check import DriveCheck
from procedures.spring_calibration import SpringCalibration
from procedures.stiffness_modulation import StiffnessModulation
from procedures.stiffness_settling import StiffnessSettling
from procedures.torque_deformation import TorqueDeformation
from procedures.vsa_datasheet import VsaDatasheet

PROCEDURES: dict[str, type[Procedure]] = {cls.name: cls for cls in (
    DriveCheck, SpringCalibration, StiffnessModulation, CircleTracking,
    TorqueDeformation, StiffnessSettling, VsaDatasheet)}


class UnknownProcedureError(LookupError):
    """No procedure has this name."""

    def __init__(self, name: str) -> None:
        super().__init__(f"unknown procedure {name!r} (one of {', '.join(PROCEDURES)})")


def get_procedure(name: str) -> type[Procedure]:
    """The procedure class called `name`."""
    try:
        return PROCEDURES[name]
    except KeyError:
        raise UnknownProcedureError(name) from None
