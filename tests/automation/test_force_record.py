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
    assert r.schema_version == 4
    row = r.rows()[0]
    assert row["break_force_mN"] is None and row["simulated_break_force_mN"] == 3.7  # kept, not lost
    assert r.tests() == []
    r.close()
    ro = MeasurementRecord(path, read_only=True)
    assert ro.tests() == []
    ro.close()
