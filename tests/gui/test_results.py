"""The results (issue 18): Export CSV writes what the table shows, from any run opened; the table has
the CSV's columns; the operator is told before the run folder changes."""

from __future__ import annotations

import csv
import json
from types import SimpleNamespace

from fibrobot_core.automation.sequence import CycleResult


def _result(outcome, cause=None, *, length=1200.0, width=21.5, curl=0.12, overrides=0):
    return CycleResult("dry-fiber", outcome, cause, cycle_s=31.2, compute_s=0.81,
                       target={"id": 3, "kind": "fiber", "length_um": length, "width_um": width, "curl": curl},
                       overrides=[{"gripper": "N", "displacement_um": 40.0}] * overrides, params_hash="0123456789ab")


def _run_folder(tmp_path, results) -> str:
    folder = tmp_path / "20261217T070000_dry-fiber"
    folder.mkdir()
    with (folder / "cycles.jsonl").open("w", encoding="utf-8") as f:
        for k, r in enumerate(results):
            f.write(json.dumps({"cycle": k + 1, "seed": None, **r.to_dict()}) + "\n")
    return str(folder)


def _table(window) -> list[list[str]]:
    t = window.table
    return [[t.item(r, c).text() for c in range(t.columnCount())] for r in range(t.rowCount())]


def test_export_after_opening_a_run_folder_writes_its_rows_and_says_how_many(idle_window, tmp_path):
    results = [_result("success"), _result("failure", "S did not close", overrides=2), _result("nothing", length=0)]
    idle_window.open_run(_run_folder(tmp_path, results))
    assert idle_window.table.rowCount() == 3
    out = tmp_path / "r.csv"
    idle_window.export_csv(str(out))
    rows = list(csv.reader(out.open(encoding="utf-8")))
    assert len(rows) == 4  # the header and the three cycles shown
    assert [r[2] for r in rows[1:]] == ["success", "failure", "nothing"]
    assert "3 result rows" in idle_window.log.toPlainText() and str(out) in idle_window.log.toPlainText()


def test_the_table_has_the_csvs_columns_and_values(idle_window, tmp_path):
    results = [_result("success", curl=0.25), _result("failure", "S did not close", width=30.0, overrides=1)]
    idle_window.open_run(_run_folder(tmp_path, results))
    t = idle_window.table
    headers = [t.horizontalHeaderItem(c).text() for c in range(t.columnCount())]
    out = tmp_path / "r.csv"
    idle_window.export_csv(str(out))
    rows = list(csv.reader(out.open(encoding="utf-8")))
    assert len(headers) == len(rows[0])
    for name in ("width", "curl", "overrides"):
        assert any(name in h for h in headers) and any(name in c for c in rows[0])
    shown = _table(idle_window)
    assert shown[1][headers.index("width µm")] == "30.0" and shown[0][headers.index("curl")] == "0.250"
    assert shown[1][headers.index("overrides")] == "1" and rows[2][rows[0].index("overrides")] == "1"
    assert shown[1][headers.index("cause")] == "S did not close"
    # the parameter tree each cycle ran with: its hash (the run folder's params/<hash>.toml)
    assert shown[0][headers.index("params")] == "0123456789ab" == rows[1][rows[0].index("params_hash")]


def test_this_runs_cycles_come_back_after_an_opened_run_and_are_exported(idle_window, tmp_path):
    w = idle_window
    for r in (_result("success"), _result("success")):
        w._finished(r)
    w.open_run(_run_folder(tmp_path, [_result("failure", "x")]))
    assert w.table.rowCount() == 1
    w._finished(_result("success"))  # a new cycle: back to this run's three
    assert [row[0] for row in _table(w)] == ["1", "2", "3"]
    w.export_csv(str(tmp_path / "mine.csv"))
    assert len((tmp_path / "mine.csv").read_text(encoding="utf-8").splitlines()) == 4


def test_the_operator_is_told_before_a_mode_switch_or_a_calibration_changes_the_run_folder(idle_window,
                                                                                             monkeypatch):
    w = idle_window
    for r in (_result("success"), _result("failure", "x")):
        w._finished(r)
    said_before = {}
    monkeypatch.setattr(w.session, "set_mode", lambda mode: said_before.setdefault("mode", w.log.toPlainText()))
    monkeypatch.setattr(w.session, "use_calibration",
                        lambda path: said_before.setdefault("calibration", w.log.toPlainText()))
    w.controls.mode.setCurrentText("bond")
    w._choose_mode(w.controls.mode.currentIndex())
    assert "new run folder" in said_before["mode"] and "2 cycles" in said_before["mode"]
    assert "new run folder" in w.statusBar().currentMessage()
    w.wizard = SimpleNamespace(saved_to="/data/calibrations/rig/N.json")
    w._calibration_done(1)
    w.wizard = None
    assert "new run folder" in said_before["calibration"].split("calibration saved")[-1]
