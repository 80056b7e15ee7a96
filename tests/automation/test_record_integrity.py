"""The record refuses what it cannot trust: damaged files (quick_check), files that are not
Fibrobot records (reading commands never write into them), records made only where there is
none, and the previous schema read as it is and migrated when written."""

from __future__ import annotations

import hashlib
import json
import re
import sqlite3
from types import SimpleNamespace

import pytest

from fibrobot_core.automation.record import APPLICATION_ID, MIGRATIONS, SCHEMA_VERSION, MeasurementRecord
from fibrobot_core.automation.run_folder import RunFolder
from fibrobot_core.cli import main
from fibrobot_core.errors import BadInputError


def _result(i):
    return SimpleNamespace(outcome="success" if i % 3 else "failure", cause=None if i % 3 else "slipped (N)",
                           cycle_s=9.0, compute_s=0.4, grasp_points_um={"N": [1, 2, 3]}, break_force_mN=None,
                           steps=[("acquire", 0.1)], overrides=[],
                           target={"kind": "fiber", "length_um": 1000.0 + i, "width_um": 30.0, "curl": 0.1,
                                   "centerline_um": [[0, 0, 0], [1000.0 + i, 0, 0]] * 20})


def a_record(path, n=60):
    r = MeasurementRecord(path)
    run = r.start_run(mode="wet", rig="sim")
    for i in range(1, n + 1):
        r.add(run, i, _result(i))
    r.close()
    return path


def version_1_record(path, n=5):
    """A record as Fibrobot wrote it before schema 2 (no application id)."""
    db = sqlite3.connect(path)
    for statement in MIGRATIONS[1]:
        db.execute(statement)
    db.execute("PRAGMA user_version = 1")
    db.execute("INSERT INTO runs (started, mode) VALUES ('2026-01-01T00:00:00', 'wet')")
    for i in range(1, n + 1):
        db.execute("INSERT INTO handled (run_id, cycle, kind, outcome, length_um, cycle_s, created) "
                   "VALUES (1, ?, 'fiber', 'success', ?, 5.0, '2026-01-01T00:00:00')", (i, 900.0 + i))
    db.commit()
    db.close()
    return path


def damaged_record(path):
    a_record(path, n=200)
    db = sqlite3.connect(path)
    page_size = db.execute("PRAGMA page_size").fetchone()[0]
    root = db.execute("SELECT rootpage FROM sqlite_master WHERE name = 'handled'").fetchone()[0]
    db.close()
    data = bytearray(path.read_bytes())
    start = (root - 1) * page_size
    data[start + 12:start + 400] = b"\xa5" * 388  # the handled table's root page: its child pointers overwritten
    path.write_bytes(bytes(data))
    return path


def foreign_sqlite(path):
    db = sqlite3.connect(path)
    db.execute("CREATE TABLE photos (id INTEGER PRIMARY KEY, name TEXT)")
    db.execute("INSERT INTO photos (name) VALUES ('holiday')")
    db.commit()
    db.close()
    return path


def empty_sqlite(path):
    db = sqlite3.connect(path)
    db.execute("PRAGMA user_version = 0")
    db.execute("VACUUM")  # writes the header: a valid database without tables
    db.close()
    assert path.stat().st_size > 0
    return path


NOT_RECORDS = {
    "empty file": (lambda p: p.write_bytes(b"") or p, "empty file"),
    "text file": (lambda p: (p.write_text("run,cycle\n1,2\n"), p)[1], "not an SQLite database"),
    "foreign SQLite": (foreign_sqlite, "not a Fibrobot record .*photos"),
    "SQLite without tables": (empty_sqlite, "not a Fibrobot record .*empty SQLite database"),
    "damaged record": (damaged_record, r"damaged .*\.recover"),
}


def _digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _siblings(path):
    """The files beside ``path`` (less SQLite's own -wal and -shm of a WAL-mode database, which a
    read-only connection makes empty when they are missing)."""
    return sorted(p.name for p in path.parent.iterdir()
                  if not (p.name in (path.name + "-wal", path.name + "-shm") and _wal_mode(path)))


def _wal_mode(path):
    header = path.read_bytes()[:20]
    return len(header) == 20 and header.startswith(b"SQLite format 3\x00") and header[18:20] == b"\x02\x02"


@pytest.mark.parametrize("kind", sorted(NOT_RECORDS))
@pytest.mark.parametrize("command", [["summary"], ["export", "--csv", "OUT"]])
def test_reading_commands_refuse_what_is_not_a_good_record_and_leave_it_as_it_was(kind, command, tmp_path,
                                                                                  capsys):
    make, message = NOT_RECORDS[kind]
    path = make(tmp_path / "r.sqlite")
    before, files = _digest(path), _siblings(path)
    argv = ["record", command[0], str(path), *[str(tmp_path / "out.csv") if a == "OUT" else a for a in command[1:]]]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("fibrobot: error: ") and "Traceback" not in err
    assert re.search(message, err), err
    assert _digest(path) == before and _siblings(path) == files  # nothing written into it, nothing beside it


@pytest.mark.parametrize("kind", sorted(NOT_RECORDS))
def test_a_run_refuses_to_write_into_what_is_not_a_good_record(kind, tmp_path):
    make, message = NOT_RECORDS[kind]
    path = make(tmp_path / "record.sqlite")
    before = _digest(path)
    with pytest.raises(BadInputError, match=message):
        RunFolder(tmp_path, "wet")
    assert _digest(path) == before
    assert [p.name for p in tmp_path.iterdir()] == ["record.sqlite"]  # no run folder left behind


def test_a_damaged_record_is_refused_with_the_recovery_advice(tmp_path, capsys):
    path = damaged_record(tmp_path / "r.sqlite")
    assert main(["record", "summary", str(path)]) == 2
    err = capsys.readouterr().err
    assert f'sqlite3 {path} ".recover" | sqlite3 {path}.recovered.sqlite' in err


def test_a_good_record_passes_the_check_and_reads(tmp_path, capsys):
    path = a_record(tmp_path / "r.sqlite")
    before = _digest(path)
    assert main(["record", "summary", str(path), "--json", str(tmp_path / "s.json")]) == 0
    assert json.loads((tmp_path / "s.json").read_text())["handled"] == 60
    assert _digest(path) == before  # reading leaves the file as it was


def test_a_new_record_is_made_only_where_none_exists_and_says_what_it_is(tmp_path):
    path = tmp_path / "sub" / "record.sqlite"
    r = MeasurementRecord(path)
    assert r.schema_version == SCHEMA_VERSION
    assert r.db.execute("PRAGMA application_id").fetchone()[0] == APPLICATION_ID
    r.close()
    assert sorted(p.name for p in path.parent.iterdir()) == ["record.sqlite"]  # no temporary file left
    with pytest.raises(BadInputError, match="no measurement record"):
        MeasurementRecord(tmp_path / "none.sqlite", read_only=True)
    assert not (tmp_path / "none.sqlite").exists()
    with pytest.raises(BadInputError, match="is a folder"):
        MeasurementRecord(tmp_path / "sub")


def test_the_previous_schema_is_read_as_it_is_and_migrated_when_written(tmp_path, capsys):
    path = version_1_record(tmp_path / "record.sqlite")
    before = _digest(path)
    assert main(["record", "summary", str(path), "--json", str(tmp_path / "s.json")]) == 0
    assert json.loads((tmp_path / "s.json").read_text())["handled"] == 5
    assert _digest(path) == before  # still version 1: reading migrates nothing
    r = MeasurementRecord(path, read_only=True)
    assert r.schema_version == 1
    r.close()
    run = RunFolder(tmp_path, "wet")  # a run writes into it: migrated first
    assert run.record.schema_version == SCHEMA_VERSION
    assert run.record.db.execute("PRAGMA application_id").fetchone()[0] == APPLICATION_ID
    run.record.add(run.run_id, 1, _result(1))
    assert [r["cycle"] for r in run.record.rows()] == [1, 2, 3, 4, 5, 1]  # the old rows kept
    run.close()


def test_a_record_of_a_newer_fibrobot_is_refused_for_reading_and_writing(tmp_path):
    path = a_record(tmp_path / "r.sqlite", n=1)
    db = sqlite3.connect(path)
    db.execute(f"PRAGMA user_version = {SCHEMA_VERSION + 1}")
    db.close()
    for read_only in (True, False):
        with pytest.raises(BadInputError, match="use a newer Fibrobot"):
            MeasurementRecord(path, read_only=read_only)


@pytest.mark.parametrize("where, message", [
    ("folder", "is a folder"),
    ("under a file", "is a file, not a folder"),
    ("", "needs --csv"),
])
def test_export_paths_that_cannot_take_the_csv_are_one_line_exit_2(where, message, tmp_path, capsys):
    path = a_record(tmp_path / "r.sqlite", n=3)
    (tmp_path / "plain").write_text("x")
    target = {"folder": str(tmp_path), "under a file": str(tmp_path / "plain" / "out.csv"), "": None}[where]
    argv = ["record", "export", str(path)] + (["--csv", target] if target else [])
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_export_of_a_run_the_record_does_not_hold(tmp_path, capsys):
    path = a_record(tmp_path / "r.sqlite", n=3)
    assert main(["record", "export", str(path), "--csv", str(tmp_path / "o.csv"), "--run", "7"]) == 2
    assert "holds no run 7 (run 1)" in capsys.readouterr().err
    assert not (tmp_path / "o.csv").exists()
    assert main(["record", "export", str(path), "--csv", str(tmp_path / "o.csv"), "--run", "1"]) == 0
    assert len((tmp_path / "o.csv").read_text().splitlines()) == 4


def test_a_new_record_is_as_readable_as_any_new_file(tmp_path):
    import os

    umask = os.umask(0o022)
    try:
        path = a_record(tmp_path / "record.sqlite", n=1)
    finally:
        os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o644
