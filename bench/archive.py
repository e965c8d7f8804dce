"""Where runs are indexed: the embedded SQLite file OUT/index.sqlite, another SQLite file,
or a lab's shared PostgreSQL archive.

The location is, first found: `--index URL|FILE` on the command line; `[archive] url` of
the user config (`$STIFFBENCH_CONFIG`, else `$XDG_CONFIG_HOME/stiffbench/config.toml`,
else `~/.config/stiffbench/config.toml`); else OUT/index.sqlite. A user config is the
station's, not the run's: it never lands in a run folder, so a URL there may name a
password (better: `~/.pgpass` or `PGPASSWORD`, which PostgreSQL's client library reads).

    [archive]
    url = "postgresql://bench@archive.lab:5432/stiffbench"
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from protocols.errors import BadInputError

INDEX_NAME = "index.sqlite"
POSTGRESQL_SCHEMES = ("postgresql://", "postgres://")
USER_CONFIG_KEYS = {"archive": {"url"}}


class ArchiveLocationError(BadInputError):
    """An `--index` or `[archive] url` that names no index this program can use."""


@dataclass(frozen=True)
class ArchiveLocation:
    """An index: a SQLite file (`target` its path) or a PostgreSQL URL (libpq's URI)."""

    kind: Literal["sqlite", "postgresql"]
    target: str

    @property
    def path(self) -> Path:
        """The SQLite file (only for kind "sqlite")."""
        return Path(self.target)

    def describe(self) -> str:
        """The location for messages: the file, or the URL with any password hidden."""
        if self.kind == "sqlite":
            return self.target
        return re.sub(r"(://[^:/@]*:)[^@]*@", r"\1***@", self.target)


def parse_location(text: str) -> ArchiveLocation:
    """`postgresql://...` (or `postgres://`), `sqlite:///PATH` (SQLAlchemy's form: four
    slashes before an absolute path), or a file path."""
    text = text.strip()
    if text.startswith(POSTGRESQL_SCHEMES):
        return ArchiveLocation("postgresql", text)
    if text.startswith("sqlite:///"):
        return ArchiveLocation("sqlite", text.removeprefix("sqlite:///"))
    if re.match(r"^[A-Za-z][A-Za-z0-9+.-]*://", text):
        raise ArchiveLocationError(f"index {text.split('://')[0]}://...: not an index "
                                   "(postgresql://USER@HOST/DB, sqlite:///FILE or a file path)")
    if not text:
        raise ArchiveLocationError("an empty index location")
    return ArchiveLocation("sqlite", text)


def user_config_path() -> Path:
    """Where the user config is looked for (it need not exist)."""
    explicit = os.environ.get("STIFFBENCH_CONFIG")
    if explicit:
        return Path(explicit)
    base = os.environ.get("XDG_CONFIG_HOME") or str(Path.home() / ".config")
    return Path(base) / "stiffbench" / "config.toml"


def _user_archive_url() -> str | None:
    """`[archive] url` of the user config, None when there is none."""
    from bench.config import ConfigError, read_toml

    path = user_config_path()
    if not path.is_file():
        return None
    document = read_toml(path)
    for section, value in document.items():
        if section not in USER_CONFIG_KEYS or not isinstance(value, Mapping):
            raise ConfigError(f"user config '{path}': unknown key '{section}' (tables: "
                              f"{', '.join(USER_CONFIG_KEYS)})")
        unknown = set(value) - USER_CONFIG_KEYS[section]
        if unknown:
            raise ConfigError(f"user config '{path}': unknown key '{section}."
                              f"{sorted(unknown)[0]}'")
    url = document.get("archive", {}).get("url")
    if url is not None and not isinstance(url, str):
        raise ConfigError(f"user config '{path}': 'archive.url' must be a string")
    return url


def archive_location(out_dir: Path, explicit: str | None = None) -> ArchiveLocation:
    """The index runs under `out_dir` go to (see the module docstring)."""
    text = explicit if explicit is not None else _user_archive_url()
    if text is None:
        return ArchiveLocation("sqlite", str(out_dir / INDEX_NAME))
    return parse_location(text)
