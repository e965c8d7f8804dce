"""What a vendor tool needs to decode a run's trace, written into the run folder.

- dictionaries/NAME-nodeID.eds|.dcf: the object dictionary each node was driven with (the
  config's od_file copied as it is, else the dictionary the master built, exported as EDS).
- pdo_mapping.dbc: every PDO the master configured, as a CAN database (cantools), so Vector
  CANalyzer, PCAN-Explorer, SavvyCAN or cantools show named signals. Signals are scaled to SI
  where the drivers convert them (position rad or m, velocity rad/s, torque N m, encoder rad,
  force N), so a decoded trace reads like signals.parquet; raw otherwise (statusword, ...).
"""

from __future__ import annotations

import re
import shutil
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bench.config import RunConfig
from bench.run_folder import RunFolder
from protocols.cobid import SYNC
from protocols.datatypes import FLOAT_TYPES, SIGNED_TYPES
from protocols.objects import (
    POSITION_ACTUAL_VALUE,
    TARGET_POSITION,
    TARGET_TORQUE,
    TARGET_VELOCITY,
    TORQUE_ACTUAL_VALUE,
    VELOCITY_ACTUAL_VALUE,
)
from protocols.od import find_variable
from protocols.pdo import PdoLayout

_POSITIONS = (POSITION_ACTUAL_VALUE, TARGET_POSITION)
_TORQUES = (TORQUE_ACTUAL_VALUE, TARGET_TORQUE)
_VELOCITIES = (VELOCITY_ACTUAL_VALUE, TARGET_VELOCITY)


@dataclass(frozen=True)
class NodePdo:
    """One configured PDO of a node: node name, driver, layout, direction and number."""

    node: str
    driver: Any
    layout: PdoLayout
    direction: str
    """"TPDO" (node -> master) or "RPDO" (master -> node)."""
    number: int


def configured_pdos(drivers: Mapping[str, Any]) -> Iterator[NodePdo]:
    """Every PDO the drivers configured (drivers with `tpdos`/`rpdos` or one `tpdo`)."""
    for node, driver in drivers.items():
        tpdos = tuple(getattr(driver, "tpdos", ())) or (
            (driver.tpdo,) if hasattr(driver, "tpdo") else ())
        for direction, layouts in (("TPDO", tpdos), ("RPDO", tuple(getattr(driver, "rpdos",
                                                                            ())))):
            for n, layout in enumerate(layouts, start=1):
                if isinstance(layout, PdoLayout) and layout.valid:
                    yield NodePdo(node, driver, layout, direction, n)


def si_scale(driver: Any, index: int, single_entry: bool) -> tuple[float, str]:
    """(factor, unit) turning the raw value of object `index` into the SI value the driver
    reports; (1, "") where it reports the raw value."""
    units = getattr(driver, "units", None)
    if units is not None:
        if index in _POSITIONS:
            if getattr(units, "mm_per_rev", None) is not None:
                return units.increments_to_m(1), "m"
            return units.increments_to_rad(1), "rad"
        if index in _TORQUES:
            return units.permille_to_nm(1), "N m"
        if index in _VELOCITIES:
            return units.rpm_to_rad_s(1), "rad/s"
    if single_entry and hasattr(driver, "rad_per_count"):
        return float(driver.rad_per_count), "rad"
    if single_entry and hasattr(driver, "newtons_per_unit"):
        return float(driver.newtons_per_unit), "N"
    return 1.0, ""


def _identifier(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", text).strip("_")


def signal_name(node: str, od: Any, index: int, sub: int) -> str:
    """`NODE_Object_name` (a DBC identifier) of a mapped object."""
    variable = find_variable(od, index, sub) if od is not None else None
    name = variable.name if variable is not None and variable.name else f"0x{index:04X}_{sub}"
    return _identifier(f"{node}_{name}")


def pdo_database(drivers: Mapping[str, Any]) -> Any:
    """The cantools database of every configured PDO (and SYNC)."""
    from cantools.database.can import Database, Message, Node, Signal
    from cantools.database.conversion import BaseConversion

    messages = [Message(SYNC, "SYNC", 0, [], senders=["master"],
                        comment="SYNC: starts cycle n (n-th SYNC in the trace)")]
    for pdo in configured_pdos(drivers):
        signals = []
        bit = 0
        single = len(pdo.layout.entries) == 1
        for entry in pdo.layout.entries:
            factor, unit = si_scale(pdo.driver, entry.index, single)
            is_float = entry.data_type in FLOAT_TYPES
            name = signal_name(pdo.node, getattr(pdo.driver, "od", None), entry.index,
                               entry.sub)
            signals.append(Signal(
                name, bit, entry.bits, "little_endian", entry.data_type in SIGNED_TYPES,
                conversion=BaseConversion.factory(scale=factor, offset=0.0, is_float=is_float),
                unit=unit or None, comment=f"0x{entry.index:04X}:{entry.sub:02X}"))
            bit += entry.bits
        sender = pdo.node if pdo.direction == "TPDO" else "master"
        messages.append(Message(pdo.layout.can_id, f"{pdo.node}_{pdo.direction}{pdo.number}",
                                pdo.layout.size, signals, senders=[sender],
                                comment=f"{pdo.direction}{pdo.number} of {pdo.node}"))
    nodes = [Node("master"), *(Node(name) for name in drivers)]
    return Database(messages=messages, nodes=nodes)


def write_dbc(path: Path, drivers: Mapping[str, Any]) -> None:
    """pdo_mapping.dbc of the configured PDOs."""
    path.write_text(pdo_database(drivers).as_dbc_string(), encoding="utf-8")


def write_dictionaries(directory: Path, config: RunConfig, drivers: Mapping[str, Any]) -> None:
    """Each node's EDS/DCF: its od_file copied, else the master's dictionary exported."""
    from canopen.objectdictionary import export_od

    directory.mkdir(exist_ok=True)
    for name, node in config.nodes.items():
        node_id = getattr(node, "node_id", None)
        od_file = getattr(node, "od_file", None)
        stem = f"{name}-{node_id}" if node_id is not None else name
        if od_file:
            source = Path(od_file)
            shutil.copyfile(source, directory / f"{stem}{source.suffix.lower() or '.eds'}")
            continue
        od = getattr(drivers.get(name), "od", None)
        if od is not None:
            export_od(od, str(directory / f"{stem}.eds"), doc_type="eds")


def write_vendor_files(folder: RunFolder, config: RunConfig, drivers: Mapping[str, Any]
                       ) -> None:
    """The dictionaries and the DBC of a run (after its nodes were configured)."""
    write_dictionaries(folder.dictionaries, config, drivers)
    write_dbc(folder.dbc, drivers)
