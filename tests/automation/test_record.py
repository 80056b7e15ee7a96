"""The measurement record: schema and migration, CSV and statistics, and a kill -9 that loses nothing committed."""

from __future__ import annotations

import csv
import os
import signal
import sqlite3
import subprocess
import sys
import time
from types import SimpleNamespace

import pytest

from fibrobot_core.automation.record import APPLICATION_ID, CSV_COLUMNS, SCHEMA_VERSION, MeasurementRecord
from fibrobot_core.errors import BadInputError


def _result(outcome="success", length=1500.0, cause=None, force=None):
    return SimpleNamespace(outcome=outcome, cause=cause, cycle_s=9.0, compute_s=0.4, grasp_points_um={"N": [1, 2, 3]},
                           break_force_mN=force, steps=[("acquire", 0.1)], overrides=[],
                           target={"kind": "fiber", "length_um": length, "width_um": 30.0, "curl": 0.1,
                                   "centerline_um": [[0, 0, 0], [length, 0, 0]]})


def test_a_new_record_has_the_schema_in_wal_mode(tmp_path):
    r = MeasurementRecord(tmp_path / "r.sqlite")
    assert r.schema_version == SCHEMA_VERSION
    assert r.db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    tables = {t for (t,) in r.db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    assert {"runs", "handled", "overrides"} <= tables
    r.close()


def test_rows_csv_and_summary(tmp_path):
    r = MeasurementRecord(tmp_path / "r.sqlite")
    run = r.start_run(mode="dry-fiber", rig="sim")
    for i, (outcome, length) in enumerate([("success", 1000.0), ("success", 2000.0), ("failure", 1500.0)]):
        r.add(run, i + 1, _result(outcome, length, cause=None if outcome == "success" else "did not come up (N)"))
    n = r.export_csv(tmp_path / "out.csv")
    with open(tmp_path / "out.csv", newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert n == 3 and tuple(rows[0]) == CSV_COLUMNS and rows[2]["outcome"] == "failure"
    s = r.summary()
    assert s["attempted"] == 3 and s["successes"] == 2 and s["success_rate"] == pytest.approx(2 / 3, abs=1e-4)
    assert s["failures"] == {"did not come up": 1}
    assert s["length_um"]["mean"] == pytest.approx(1500.0) and sum(s["length_um"]["histogram"]["counts"]) == 2
    r.close()


def test_a_newer_schema_or_a_foreign_file_is_refused_clearly(tmp_path):
    newer = tmp_path / "newer.sqlite"
    db = sqlite3.connect(newer)
    db.execute(f"PRAGMA application_id = {APPLICATION_ID}")  # a Fibrobot record, of a later Fibrobot
    db.execute("PRAGMA user_version = 99")
    db.close()
    with pytest.raises(BadInputError, match="schema version 99"):
        MeasurementRecord(newer)
    junk = tmp_path / "junk.sqlite"
    junk.write_bytes(b"this is not a database" * 100)
    with pytest.raises(BadInputError, match="not a Fibrobot record"):
        MeasurementRecord(junk)


WRITER = """
import sys, time
from types import SimpleNamespace
from fibrobot_core.automation.record import MeasurementRecord
r = MeasurementRecord(sys.argv[1])
run = r.start_run(mode="wet")
i = 0
while True:
    i += 1
    res = SimpleNamespace(outcome="success", cause=None, cycle_s=1.0, compute_s=0.1, grasp_points_um={},
                          break_force_mN=None, steps=[], overrides=[{"gripper": "N", "displacement_um": 1.0,
                          "forced": False, "warnings": []}], target={"kind": "fiber", "length_um": float(i),
                          "width_um": 20.0, "curl": 0.0, "centerline_um": [[0, 0, 0]] * 500})
    r.add(run, i, res)
    print(i, flush=True)
"""


@pytest.mark.skipif(sys.platform == "win32", reason="kill -9 is POSIX")
def test_kill_9_while_writing_loses_nothing_committed_and_never_corrupts(tmp_path, spawn):
    path = tmp_path / "r.sqlite"
    proc = spawn([sys.executable, "-c", WRITER, str(path)], stdout=subprocess.PIPE, text=True,
                 env={**os.environ, "PYTHONPATH": os.getcwd()})
    committed = 0
    deadline = time.monotonic() + 60
    while committed < 40 and time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        committed = int(line)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert committed >= 40
    r = MeasurementRecord(path)
    assert r.integrity_ok()
    n = r.db.execute("SELECT COUNT(*) FROM handled").fetchone()[0]
    assert n >= committed  # every row it said was committed is there (and perhaps one more)
    lengths = [x for (x,) in r.db.execute("SELECT length_um FROM handled ORDER BY id")]
    assert lengths == [float(i) for i in range(1, n + 1)]  # no half-written row, no gap
    overrides = r.db.execute("SELECT COUNT(*) FROM overrides").fetchone()[0]
    assert overrides == n  # each row came with its override, in the same transaction
    r.close()
