"""Fixtures of the bench tests: a throw-away PostgreSQL server for the archive tests
(`postgres_url`): initdb on a temporary folder, a loopback port, started and stopped by the
tests themselves; each test gets a database of its own (`archive_url`).

The server binaries are found with `pg_config --bindir` or under /usr/lib/postgresql/*/bin
(Debian's `postgresql` package, which `.ci/run` installs when neither has them). initdb
refuses to run as root, so as root the server runs as the `postgres` system user on a
folder it owns.
"""

from __future__ import annotations

import os
import pwd
import shutil
import socket
import subprocess
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

USER = "bench"
DATABASE = "stiffbench"


def server_binaries() -> Path | None:
    """The folder holding initdb and pg_ctl, None when this machine has none."""
    candidates = []
    pg_config = shutil.which("pg_config")
    if pg_config is not None:
        done = subprocess.run([pg_config, "--bindir"], capture_output=True, text=True,
                              check=False)
        candidates.append(Path(done.stdout.strip()))
    candidates += sorted(Path("/usr/lib/postgresql").glob("*/bin"), reverse=True)
    for folder in candidates:
        if (folder / "initdb").is_file() and (folder / "pg_ctl").is_file():
            return folder
    return None


def why_not() -> str | None:
    """Why no server can be started here (None: one can)."""
    if server_binaries() is None:
        return ("no PostgreSQL server binaries (initdb, pg_ctl) on this machine: install "
                "Debian's `postgresql` package (.ci/run does)")
    if os.geteuid() == 0:
        try:
            pwd.getpwnam("postgres")
        except KeyError:
            return "running as root and no `postgres` user to run initdb as"
    return None


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


@contextmanager
def postgres_server() -> Iterator[str]:
    """Start a server on 127.0.0.1 with a database `stiffbench`; yield its URL; stop it."""
    import psycopg

    binaries = server_binaries()
    assert binaries is not None, why_not()
    folder = Path(tempfile.mkdtemp(prefix="stiffbench-pg-"))
    as_user: list[str] = []
    if os.geteuid() == 0:
        account = pwd.getpwnam("postgres")
        os.chown(folder, account.pw_uid, account.pw_gid)
        as_user = ["runuser", "-u", "postgres", "--"]
    data, port = folder / "data", _free_port()

    def run(*command: str) -> None:
        done = subprocess.run([*as_user, *command], capture_output=True, text=True,
                              timeout=120, check=False)
        assert done.returncode == 0, f"{command[0]} failed: {done.stderr or done.stdout}"

    try:
        run(str(binaries / "initdb"), "-D", str(data), "-U", USER, "--auth=trust",
            "-E", "UTF8", "--no-sync")
        run(str(binaries / "pg_ctl"), "-D", str(data), "-l", str(folder / "server.log"),
            "-w", "-t", "60", "-o",
            f"-p {port} -h 127.0.0.1 -k {folder} -c fsync=off -c max_connections=50",
            "start")
        base = f"postgresql://{USER}@127.0.0.1:{port}"
        deadline = time.monotonic() + 30
        while True:
            try:
                with psycopg.connect(f"{base}/postgres", autocommit=True) as connection:
                    connection.execute(f"CREATE DATABASE {DATABASE}")
                break
            except psycopg.OperationalError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)
        yield f"{base}/{DATABASE}"
    finally:
        if (data / "postmaster.pid").exists():
            run(str(binaries / "pg_ctl"), "-D", str(data), "-m", "immediate", "-w", "stop")
        shutil.rmtree(folder, ignore_errors=True)


def fresh_database(url: str, name: str) -> str:
    """A new empty database on the server of `url`; its URL."""
    import psycopg

    with psycopg.connect(url, autocommit=True) as connection:
        connection.execute(f"CREATE DATABASE {name}")
    return url.rsplit("/", 1)[0] + f"/{name}"


@pytest.fixture(scope="session")
def postgres_url() -> Iterator[str]:
    """The URL of a PostgreSQL server for this test session (skipped where none can run)."""
    reason = why_not()
    if reason is not None:
        pytest.skip(reason)
    with postgres_server() as url:
        yield url


@pytest.fixture
def archive_url(postgres_url: str, request: pytest.FixtureRequest) -> str:
    """An empty database of its own for the test."""
    name = "t_" + "".join(c if c.isalnum() else "_" for c in request.node.name.lower())[:50]
    return fresh_database(postgres_url, name)


@pytest.fixture
def new_database(postgres_url: str) -> Callable[[str], str]:
    """Make another empty database by name; its URL."""
    return lambda name: fresh_database(postgres_url, name)
