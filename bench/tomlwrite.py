"""Write a nested dict as TOML (the effective config of a run); tomllib only reads."""

import json
import math
from collections.abc import Mapping


def literal(value: object) -> str:
    """One TOML value: bool, int, float, string, array or inline table."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        return repr(value) if math.isfinite(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, str):
        return quote(value)
    if isinstance(value, Mapping):
        return "{ " + ", ".join(f"{_key(k)} = {literal(v)}" for k, v in value.items()) + " }"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(literal(item) for item in value) + "]"
    raise TypeError(f"cannot write {type(value).__name__} as TOML")


def _key(key: str) -> str:
    """A bare key where TOML allows one, else a quoted key."""
    bare = key and all(c.isalnum() or c in "_-" for c in key) and key.isascii()
    return key if bare else quote(key)


def quote(text: str) -> str:
    """A TOML basic string: JSON's escapes, non-ASCII kept, DEL escaped as TOML wants."""
    return json.dumps(text, ensure_ascii=False).replace("\x7f", "\\u007F")


def _table(lines: list[str], path: tuple[str, ...], table: Mapping[str, object]) -> None:
    """Append `table` (its scalars first, then its sub-tables) under header `path`."""
    scalars = {k: v for k, v in table.items() if not isinstance(v, Mapping)}
    tables = {k: v for k, v in table.items() if isinstance(v, Mapping)}
    if path and (scalars or not tables):
        lines.append(f"\n[{'.'.join(_key(p) for p in path)}]")
    lines.extend(f"{_key(k)} = {literal(v)}" for k, v in scalars.items())
    for key, sub in tables.items():
        _table(lines, (*path, key), sub)


def dumps(document: Mapping[str, object]) -> str:
    """`document` as TOML text (TOML has no null: leave None values out before)."""
    lines: list[str] = []
    _table(lines, (), document)
    return "\n".join(lines).lstrip("\n") + "\n"
