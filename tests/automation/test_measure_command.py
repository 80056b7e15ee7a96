"""``fibrobot measure``: a bond-shear test per trial on the simulated rig, its report with the simulator's
truth beside each measurement, the curves in the run folder and the tests in the record; bad sample
metadata refused before anything opens."""

from __future__ import annotations

import json

from fibrobot_core.automation.record import MeasurementRecord
from fibrobot_core.cli import main


def test_measure_runs_a_test_per_trial_and_reports_it_with_the_truth_beside(tmp_path, stereo_calibration, capsys):
    out = tmp_path / "report.json"
    status = main(["measure", "--sim", "--kind", "bond-shear", "--trials", "1", "--seed", "101", "--calibration",
                   str(stereo_calibration), "--run-dir", str(tmp_path / "runs"), "--json", str(out),
                   "--sample", "pulp=softwood kraft", "--sample", "humidity_percent=50"])
    assert status == 0, capsys.readouterr().err
    report = json.loads(out.read_text())
    assert report["schema_version"] == 1 and report["tested"] == 1 and report["kind"] == "bond-shear"
    (test,) = report["tests"]
    assert {"peak_force_uN", "stiffness_N_per_m", "displacement_at_break_um", "work_to_break_nJ", "failure_mode",
            "params", "truth"} <= set(test)
    assert set(test["truth"]) >= {"peak_force_uN", "failure_mode", "stiffness_N_per_m"}
    assert report["scoring"]["failure_mode_right"] == 1.0
    record = MeasurementRecord(report["record"], read_only=True)
    (row,) = record.tests()
    record.close()
    assert row["metadata"] == {"pulp": "softwood kraft", "humidity_percent": 50.0}
    assert len(list((tmp_path / "runs").glob("*/tests/*.h5"))) == 1


def test_bad_sample_metadata_is_refused_before_anything_opens(tmp_path, capsys):
    status = main(["measure", "--sim", "--kind", "tensile", "--trials", "1", "--run-dir", str(tmp_path / "runs"),
                   "--sample", "humidity_percent=200"])
    assert status == 2 and "humidity_percent 200 is outside 0 .. 100" in capsys.readouterr().err
    assert not (tmp_path / "runs").exists()
