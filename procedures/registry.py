"""Procedures by name, for `bench list` and `bench run NAME`."""

from __future__ import annotations

from procedures.base import Procedure
from procedures.drive_check import DriveCheck

PROCEDURES: dict[str, type[Procedure]] = {cls.name: cls for cls in (DriveCheck,)}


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
