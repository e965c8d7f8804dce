"""Object dictionaries from EDS/DCF files, parsed by the canopen package, and small lookups."""

from pathlib import Path

import canopen
from canopen.objectdictionary import ObjectDictionary, ODArray, ODRecord, ODVariable

from protocols import datatypes
from protocols.objects import AI_PROCESS_VALUE, POSITION_VALUE

DATA_DIR = Path(__file__).resolve().parent / "data"
EPOS4_EDS_PATH = DATA_DIR / "epos4_bench.eds"
"""The EPOS4-style EDS shipped with StiffBench (its header comment says how it was made)."""
CIA402_EDS_PATH = DATA_DIR / "cia402_servo_drive.eds"
"""A plain CiA 402 servo drive's EDS: CiA 301/402 objects only, 0x6076 in mN m."""
ENCODER_EDS_PATH = DATA_DIR / "cia406_encoder.eds"
"""The CiA 406 encoder's EDS."""
FORCE_SENSOR_EDS_PATH = DATA_DIR / "cia404_force_sensor.eds"
"""The CiA 404 measuring amplifier's EDS."""


def load_od(path: str | Path, node_id: int) -> ObjectDictionary:
    """Parse an EDS or DCF file; `$NODEID` expressions are resolved for `node_id`."""
    return canopen.import_od(str(path), node_id)


def find_variable(od: ObjectDictionary, index: int, sub: int = 0) -> ODVariable | None:
    """The variable at index:sub, or None. Only sub-indices the file declares count."""
    obj = od.get(index)
    if isinstance(obj, ODRecord | ODArray):
        return obj.subindices.get(sub)
    if isinstance(obj, ODVariable) and sub == 0:
        return obj
    return None


def has_object(od: ObjectDictionary, index: int, sub: int = 0) -> bool:
    """True when the dictionary declares index:sub."""
    return find_variable(od, index, sub) is not None


def initial_value(var: ODVariable) -> int | float | str | bytes | None:
    """Value a device starts with: the DCF's ParameterValue if given, else the DefaultValue."""
    return var.default if var.value is None else var.value


def _retyped(path: str | Path, node_id: int, index: int, sub: int,
             data_type: int) -> ObjectDictionary:
    """The parsed EDS with the process value at index:sub typed `data_type`."""
    od = load_od(path, node_id)
    var = find_variable(od, index, sub)
    if var is None:
        raise ValueError(f"{path}: no process value object 0x{index:04X}:{sub:02X}")
    var.data_type = data_type
    return od


def encoder_dictionary(node_id: int, *, signed: bool = False,
                       od_path: str | Path = ENCODER_EDS_PATH) -> ObjectDictionary:
    """The encoder's dictionary with 0x6004 UNSIGNED32, or INTEGER32 when `signed`; the
    master should load it the same way."""
    return _retyped(od_path, node_id, POSITION_VALUE, 0,
                    datatypes.INTEGER32 if signed else datatypes.UNSIGNED32)


def force_sensor_dictionary(node_id: int, *, integer: bool = False,
                            od_path: str | Path = FORCE_SENSOR_EDS_PATH
                            ) -> ObjectDictionary:
    """The force sensor's dictionary with 0x6130:01 REAL32, or INTEGER32 when `integer`; the
    master should load it the same way."""
    return _retyped(od_path, node_id, *AI_PROCESS_VALUE,
                    datatypes.INTEGER32 if integer else datatypes.REAL32)
