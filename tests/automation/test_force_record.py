"""Force tests in the record and the run folder: the curve's HDF5 file with units (and CSV), the
record's tests table (schema 4), the simulator's drawn break forces moved out of the measured column
of an older record, and an operator's exclusion that needs a reason."""

from __future__ import annotations

import json
import sqlite3
from types import SimpleNamespace

import numpy as np
import pytest

from fibrobot_core.automation.record import MIGRATIONS, MeasurementRecord
from fibrobot_core.automation.run_folder import RunFolder
from fibrobot_core.automation.test_curves import curve_csv, read_curve, write_curve
from fibrobot_core.errors import BadInputError


def _result(test=None, curve=None, force=None):
    return SimpleNamespace(outcome="success", cause=None, cycle_s=9.0, compute_s=0.4, grasp_points_um={},
                           break_force_mN=force, steps=[], overrides=[], target={"kind": "bond"}, test=test,
                           test_curve=curve, params_hash=None, rules=None,
                           to_dict=lambda: {"outcome": "success", "test": test})


TEST = {"kind": "bond-shear", "sensor": "W force", "failure_mode": "bond broke", "strength_role": "value",
        "peak_force_uN": 4012.5, "stiffness_N_per_m": 812.0, "displacement_at_break_um": 31.2,
        "work_to_break_nJ": 61.0, "span_um": None, "width_um": 28.0, "ended": "the force fell",
        "params": {"speed_um_s": 5.0}, "truth": {"peak_force_uN": 4020.0}}


def test_a_curve_file_holds_each_column_with_its_unit_and_the_test_as_attributes(tmp_path):
    curve = {"t_s": np.linspace(0, 1, 5), "force_uN": np.array([0, 1, 2, 3, 0.5]),
             "displacement_um": np.arange(5.0), "W.y_um": np.arange(5.0) - 10}
    write_curve(tmp_path / "tests" / "c0001_bond-shear.h5", curve, attrs={"kind": "bond-shear", "params": {"a": 1}})
    columns, attrs = read_curve(tmp_path / "tests" / "c0001_bond-shear.h5")
    assert np.array_equal(columns["force_uN"], curve["force_uN"]) and attrs["params"] == {"a": 1}
    import h5py

    with h5py.File(tmp_path / "tests" / "c0001_bond-shear.h5") as f:
        assert f["force_uN"].attrs["unit"] == "µN" and f["W.y_um"].attrs["unit"] == "µm"
        assert f["t_s"].attrs["unit"] == "s"
    header = curve_csv(columns).splitlines()[0]
    assert "force_uN [µN]" in header and "displacement_um [µm]" in header
    (tmp_path / "x.h5").write_bytes(b"not hdf5")
    with pytest.raises(BadInputError, match="cannot be read as a force test"):
        read_curve(tmp_path / "x.h5")


def test_a_test_is_a_row_linked_to_its_curve_file_with_the_samples_metadata(tmp_path):
    run = RunFolder(tmp_path, "bond")
    run.write_sample_metadata({"pulp": "softwood kraft", "humidity_percent": 50.0})
    run.cycle_recorder(3)
    curve = {"t_s": np.arange(3.0), "force_uN": np.ones(3), "displacement_um": np.arange(3.0)}
    run.record_cycle(_result(dict(TEST), curve, force=4.0125), seed=3)
    (row,) = run.record.tests()
    assert row["failure_mode"] == "bond broke" and row["peak_force_uN"] == 4012.5
    assert row["metadata"] == {"pulp": "softwood kraft", "humidity_percent": 50.0}
    assert row["truth"] == {"peak_force_uN": 4020.0} and row["params"] == {"speed_um_s": 5.0}
    columns, attrs = read_curve(run.folder / row["curve_file"])
    assert np.array_equal(columns["force_uN"], np.ones(3)) and attrs["metadata"]["pulp"] == "softwood kraft"
    assert json.loads((run.folder / "sample.json").read_text())["humidity_percent"] == 50.0
    with pytest.raises(BadInputError, match="needs a reason"):
        run.record.exclude_test(row["id"], "  ")
    run.record.exclude_test(row["id"], "the secondary was cut by the jaw")
    assert run.record.tests()[0]["excluded"] == "the secondary was cut by the jaw"
    with pytest.raises(BadInputError, match="no test 99"):
        run.record.exclude_test(99, "a reason")
    run.close()


def test_an_older_records_drawn_break_forces_are_moved_out_of_the_measured_column(tmp_path):
    path = tmp_path / "r.sqlite"
    db = sqlite3.connect(path, isolation_level=None)
    for v in (1, 2, 3):  # the record as version 3 wrote it, the simulator's draw in break_force_mN
        for statement in MIGRATIONS[v]:
            db.execute(statement)
    db.execute("PRAGMA user_version = 3")
    db.execute("INSERT INTO runs (started, mode) VALUES ('2026-12-01', 'bond')")
    db.execute("INSERT INTO handled (run_id, cycle, outcome, break_force_mN, created) "
               "VALUES (1, 1, 'success', 3.7, 'x')")
    db.close()
    r = MeasurementRecord(path)
    assert r.schema_version == 5
    row = r.rows()[0]
    assert row["break_force_mN"] is None and row["simulated_break_force_mN"] == 3.7  # kept, not lost
    assert r.tests() == []
    r.close()
    ro = MeasurementRecord(path, read_only=True)
    assert ro.tests() == []
    ro.close()


def test_record_summary_reads_for_a_person_takes_the_run_folders_name_and_export_writes_the_curves(tmp_path, capsys):
    from fibrobot_core.cli import main

    run = RunFolder(tmp_path / "runs", "bond")
    for cycle, (peak, mode, role) in enumerate([(4000.0, "bond broke", "value"), (5000.0, "bond broke", "value"),
                                                (3000.0, "bond broke", "value"), (6000.0, "jaw slipped", "censored")]):
        run.cycle_recorder(cycle)
        curve = {"t_s": np.arange(4.0), "force_uN": np.array([0.0, peak / 2, peak, 10.0]),
                 "displacement_um": np.arange(4.0)}
        run.record_cycle(_result({**TEST, "peak_force_uN": peak, "failure_mode": mode, "strength_role": role},
                                 curve), seed=cycle)
    folder, record = run.folder, run.record.path
    run.close()
    assert main(["record", "summary", str(record), "--run", folder.name, "--json", str(tmp_path / "s.json")]) == 0
    out = capsys.readouterr().out
    assert "bond-shear tests: 4; bond broke 3, jaw slipped 1" in out and "95 % CI" in out and "1 censored" in out
    doc = json.loads((tmp_path / "s.json").read_text())["tests"]["bond-shear"]
    assert doc["peak_force_uN"]["n"] == 4 and doc["weibull"]["n_censored"] == 1
    assert main(["record", "summary", str(record), "--run", "20200101T000000_bond"]) == 2
    assert "no run folder named '20200101T000000_bond'" in capsys.readouterr().err
    assert main(["record", "export", str(record), "--csv", str(tmp_path / "h.csv"), "--tests",
                 str(tmp_path / "exp")]) == 0
    assert len((tmp_path / "exp" / "tests.csv").read_text().splitlines()) == 5
    curves = sorted((tmp_path / "exp" / "curves").iterdir())
    assert len(curves) == 4 and curves[0].read_text().splitlines()[0].startswith("displacement_um [µm]")


def test_a_sensor_check_is_recorded_with_its_run_and_a_version_4_record_gains_its_table(tmp_path):
    path = tmp_path / "r.sqlite"
    db = sqlite3.connect(path, isolation_level=None)
    for v in (1, 2, 3, 4):  # the record as version 4 wrote it: no sensor checks, no strain or stress
        for statement in MIGRATIONS[v]:
            db.execute(statement)
    db.execute("PRAGMA user_version = 4")
    db.close()
    record = MeasurementRecord(path)
    assert record.schema_version == 5 and record.sensor_checks() == []
    record.close()
    run = RunFolder(tmp_path / "runs", "bond", record=MeasurementRecord(path))
    check = {"format": "fibrobot.rig-compliance", "created": "2026-12-25T01:02:03+00:00", "reference": "ref x",
             "grippers": [{"gripper": "W", "compliance_um_per_uN": 0.00075}]}
    written = run.record_sensor_check(check)
    assert json.loads(written.read_text()) == check and written.parent.name == "sensor_checks"
    (row,) = run.record.sensor_checks(run.run_id)
    assert row["run_id"] == run.run_id and row["grippers"][0]["compliance_um_per_uN"] == 0.00075
    run.close()
