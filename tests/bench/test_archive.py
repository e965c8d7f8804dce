"""The run index on a real PostgreSQL server and in SQLite: one schema made by the program,
stations writing at once losing nothing, `bench runs`, `compare` and `reindex` on either,
and where the index is (--index, the user config's [archive])."""

from __future__ import annotations

import json
import os
import shutil
import sqlite3
import subprocess
import sys
import textwrap
from collections.abc import Callable
from pathlib import Path

import pytest

from bench import index
from bench.archive import ArchiveLocationError, archive_location, parse_location
from bench.cli import main
from bench.config import ConfigError
from bench.run_record import MeasurementResult, RunMetadata, RunRecord
from procedures.base import Measurement

ROOT = Path(__file__).resolve().parents[2]


def make_record(run_id: str, value: float, started: str = "2026-01-01T00:00:00+00:00",
                sweep: str = "") -> RunRecord:
    record = RunRecord(run_id=run_id, procedure="drive-check", bench="single-drive",
                       started_utc=started, seed=7, simulated=True, software_version="0",
                       bus="in-process", clock="lockstep",
                       metadata=RunMetadata(dut="SN-1", station="st-1", sweep=sweep))
    declared = Measurement("err_rad", "rad", high=1.0)
    record.measurements["err_rad"] = MeasurementResult.take(declared, value,
                                                            (value - 0.1, value + 0.1))
    record.finish((declared,), None)
    return record


def test_an_archive_on_postgresql_gets_its_schema_and_keeps_runs_whole(
        tmp_path: Path, archive_url: str) -> None:
    import psycopg

    assert index.list_runs(tmp_path, archive_url) == []  # reading an empty archive creates it
    index.add_run(tmp_path, make_record("a", 0.5, sweep="s1"), tmp_path / "a", archive_url)
    index.add_run(tmp_path, make_record("b", 2.0), tmp_path / "b", archive_url)
    index.add_run(tmp_path, make_record("b", 3.0), tmp_path / "b", archive_url)  # replaces
    runs = index.list_runs(tmp_path, archive_url)
    assert [(r.run_id, r.outcome, r.passed, r.limited, r.sweep) for r in runs] == [
        ("a", "PASS", 1, 1, "s1"), ("b", "FAIL", 0, 1, "")]
    assert [r.run_id for r in index.list_runs(tmp_path, archive_url, sweep="s1")] == ["a"]
    (record, folder), = index.archived_records(tmp_path, archive_url, run_id="b")
    measured = record.measurements["err_rad"]
    assert (measured.value, measured.interval95, measured.passed) == (3.0, (2.9, 3.1), False)
    assert record.metadata.station == "st-1" and record.seed == 7 and folder.endswith("/b")
    with psycopg.connect(archive_url) as connection:
        assert connection.execute("SELECT version FROM schema_version").fetchall() == [
            (index.SCHEMA_VERSION,)]


WRITER = textwrap.dedent("""
    import sys
    from pathlib import Path
    sys.path.insert(0, {tests!r})
    from test_archive import make_record
    from bench import index
    url, station, count = sys.argv[1], sys.argv[2], int(sys.argv[3])
    print("ready", flush=True)
    sys.stdin.readline()
    for n in range(count):
        # both stations start run n in the same second: same run id, other start time
        started = f"2026-01-01T00:00:{{n:02d}}.{{station}}00000+00:00"
        index.add_run(Path("/tmp"), make_record(f"r{{n:02d}}", n, started), Path("/tmp/x"),
                      url)
""")


def _concurrent_writers(url: str, count: int) -> None:
    script = WRITER.format(tests=str(Path(__file__).parent))
    environment = {**os.environ, "PYTHONPATH": f"{ROOT}{os.pathsep}" +
                   os.environ.get("PYTHONPATH", "")}
    writers = [subprocess.Popen([sys.executable, "-c", script, url, station, str(count)],
                                stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, env=environment)
               for station in ("1", "2")]
    for writer in writers:
        assert writer.stdout is not None and writer.stdout.readline().strip() == "ready"
    for writer in writers:  # go together: both also race to create the schema
        assert writer.stdin is not None
        writer.stdin.write("go\n")
        writer.stdin.flush()
    for writer in writers:
        _, stderr = writer.communicate(timeout=120)
        assert writer.returncode == 0, stderr


def test_two_stations_writing_at_once_to_postgresql_lose_no_run(tmp_path: Path,
                                                                 archive_url: str) -> None:
    _concurrent_writers(archive_url, 40)
    runs = index.list_runs(tmp_path, archive_url)
    assert len(runs) == 80 and len({r.key for r in runs}) == 80
    assert sorted({r.run_id for r in runs}) == [f"r{n:02d}" for n in range(40)]
    assert all(r.limited == 1 for r in runs)  # every run with its measurement


def test_two_processes_writing_at_once_to_sqlite_lose_no_run(tmp_path: Path) -> None:
    path = tmp_path / "shared.sqlite"
    _concurrent_writers(str(path), 25)
    assert len(index.list_runs(tmp_path, str(path))) == 50


def test_a_version_2_sqlite_index_is_migrated_in_place(tmp_path: Path) -> None:
    old = sqlite3.connect(tmp_path / "index.sqlite")
    old.executescript("""
        CREATE TABLE runs (run_id TEXT PRIMARY KEY, started_utc TEXT, procedure TEXT,
            bench TEXT, outcome TEXT, reason TEXT, folder TEXT, seed INTEGER,
            simulated INTEGER, bus TEXT, dut TEXT, operator TEXT, station TEXT, host TEXT,
            software_version TEXT, git_commit TEXT);
        CREATE TABLE measurements (run_id TEXT REFERENCES runs(run_id), name TEXT,
            value REAL, unit TEXT, low REAL, high REAL, passed INTEGER,
            PRIMARY KEY (run_id, name));
        INSERT INTO runs VALUES ('old', '2025-01-01T00:00:00+00:00', 'drive-check',
            'single-drive', 'PASS', '', '/x/old', 0, 1, 'in-process', 'SN-9', 'ada', '',
            'h', '0', '');
        INSERT INTO measurements VALUES ('old', 'err_rad', 0.5, 'rad', NULL, 1.0, 1);
        PRAGMA user_version = 2;
    """)
    old.close()
    runs = index.list_runs(tmp_path)
    assert [(r.run_id, r.dut, r.passed, r.limited) for r in runs] == [("old", "SN-9", 1, 1)]
    index.add_run(tmp_path, make_record("new", 0.2), tmp_path / "new")
    assert [r.run_id for r in index.list_runs(tmp_path)] == ["old", "new"]


def test_the_index_location_comes_from_the_option_then_the_user_config(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    config = tmp_path / "user.toml"
    monkeypatch.setenv("STIFFBENCH_CONFIG", str(config))
    assert archive_location(tmp_path) == parse_location(str(tmp_path / "index.sqlite"))
    config.write_text('[archive]\nurl = "postgresql://bench:secret@db.lab:5432/archive"\n')
    location = archive_location(tmp_path)
    assert location.kind == "postgresql"
    assert location.describe() == "postgresql://bench:***@db.lab:5432/archive"
    assert archive_location(tmp_path, "other.sqlite").target == "other.sqlite"
    assert parse_location("sqlite:////srv/index.sqlite").target == "/srv/index.sqlite"
    with pytest.raises(ArchiveLocationError, match="not an index"):
        parse_location("mysql://db/x")
    config.write_text('[archive]\nadress = "x"\n')
    with pytest.raises(ConfigError, match=r"unknown key 'archive\.adress'"):
        archive_location(tmp_path)


def test_an_unreachable_archive_costs_no_run(capsys: pytest.CaptureFixture[str],
                                              tmp_path: Path, postgres_url: str) -> None:
    closed = postgres_url.rsplit(":", 1)[0] + ":1/stiffbench"  # nothing listens on port 1
    code = main(["run", "drive-check", "--out", str(tmp_path), "--index", closed])
    out, err = capsys.readouterr()
    assert code == 0
    assert "not indexed" in err and "Traceback" not in err
    folder = Path(out.split()[-1])
    assert json.loads((folder / "results.json").read_text())["outcome"] == "PASS"
    assert main(["run", "drive-check", "--out", str(tmp_path), "--index", "ftp://x"]) == 2
    assert "not an index" in capsys.readouterr().err


def test_runs_compare_and_reindex_read_and_fill_the_archive(
        capsys: pytest.CaptureFixture[str], tmp_path: Path, archive_url: str,
        new_database: Callable[[str], str]) -> None:
    station_a, station_b = tmp_path / "a", tmp_path / "b"
    assert main(["run", "drive-check", "--out", str(station_a), "--dut", "SN-5",
                 "--index", archive_url]) == 0
    assert main(["run", "drive-check", "--out", str(station_b), "--dut", "SN-5",
                 "--index", archive_url, "--set", "procedure.csp_move_rad=0.5"]) == 0
    first, second = (Path(line.split()[-1]) for line in capsys.readouterr().out.splitlines()
                     if line.startswith("PASS"))
    listed = main(["runs", "--out", str(station_b), "--index", archive_url])
    out = capsys.readouterr().out
    assert listed == 0 and first.name in out and second.name in out  # both stations
    shutil.rmtree(station_a)  # station a's folder is not here: the archive still compares
    assert main(["compare", second.name, "--against", "last", "--out", str(station_b),
                 "--index", archive_url]) == 0
    out = capsys.readouterr().out
    assert f"A: {first.name}" in out and f"B: {second.name}" in out
    assert "max_following_error_rad" in out

    url = new_database("reindexed")
    assert main(["reindex", "--out", str(station_b), "--index", url]) == 0
    assert "indexed 1 run(s) in postgresql://" in capsys.readouterr().out
    assert [r.run_id for r in index.list_runs(station_b, url)] == [second.name]
