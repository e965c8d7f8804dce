"""Procedures by name, for `bench list`, `bench show NAME` and `bench run NAME`.

Each entry names its class by "module:Class" and carries what `bench list` prints, so listing
imports no procedure (and none of numpy, scipy, control or matplotlib); a procedure's module
is imported only when that procedure is shown or run.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import TYPE_CHECKING

from protocols.errors import BadInputError

if TYPE_CHECKING:
    from procedures.base import Procedure


@dataclass(frozen=True)
class ProcedureEntry:
    """A procedure: its name, the bench it runs on by default, one line about it, its class."""

    name: str
    default_bench: str
    description: str
    target: str
    """"module:Class" of the procedure."""

    def load(self) -> type[Procedure]:
        """The procedure class (its module imported on first use)."""
        module, _, attribute = self.target.partition(":")
        cls: type[Procedure] = getattr(importlib.import_module(module), attribute)
        return cls


PROCEDURES: dict[str, ProcedureEntry] = {entry.name: entry for entry in (
    ProcedureEntry("drive-check", "single-drive",
                   "enable every drive, short CSP move and CST push, check following error",
                   "procedures.drive_check:DriveCheck"),
    ProcedureEntry("spring-calibration", "cable-robot",
                   "spring rate and rest length of each cable with the in-line force sensor",
                   "procedures.spring_calibration:SpringCalibration"),
    ProcedureEntry("stiffness-modulation", "cable-robot",
                   "tension-only vs base-reconfigured stiffness optimisation, checked on the "
                   "plant", "procedures.stiffness_modulation:StiffnessModulation"),
    ProcedureEntry("circle-tracking", "cable-robot",
                   "soft vs stiffness-maximising circle tracking against the tracker",
                   "procedures.circle_tracking:CircleTracking"),
    ProcedureEntry("torque-deformation", "vsa-hd",
                   "torque-deflection and stiffness curves per preset, spring-model fit",
                   "procedures.torque_deformation:TorqueDeformation"),
    ProcedureEntry("stiffness-settling", "vsa-hd",
                   "maximum to minimum stiffness and back at maximum motor activation",
                   "procedures.stiffness_settling:StiffnessSettling"),
    ProcedureEntry("vsa-datasheet", "vsa-hd",
                   "VSA-HD datasheet (paper Table I): all figures, next to the paper's",
                   "procedures.vsa_datasheet:VsaDatasheet"),
)}
"""Every procedure, in the order `bench list` shows them."""


class UnknownProcedureError(BadInputError):
    """No procedure has this name."""

    def __init__(self, name: str) -> None:
        super().__init__(f"unknown procedure {name!r} (one of {', '.join(PROCEDURES)})")


def get_procedure(name: str) -> ProcedureEntry:
    """The entry of the procedure called `name`; UnknownProcedureError otherwise."""
    try:
        return PROCEDURES[name]
    except KeyError:
        raise UnknownProcedureError(name) from None
