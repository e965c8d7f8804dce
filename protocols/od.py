"""Object dictionaries from EDS/DCF files, parsed by the canopen package, and small lookups."""

from pathlib import Path

import canopen
from canopen.objectdictionary import ObjectDictionary, ODArray, ODRecord, ODVariable

# The EPOS4-style EDS shipped with StiffBench (its header comment says how it was made).
EPOS4_EDS_PATH = Path(__file__).resolve().parent / "data" / "epos4_bench.eds"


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
