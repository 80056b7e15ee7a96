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


def test_a_test_a_stop_cut_short_is_reported_but_neither_scored_nor_counted_as_tested():
    from types import SimpleNamespace

    from fibrobot_core.station.measurements import measurement_report

    truth = {"failure_mode": "bond broke", "peak_force_uN": 4000.0, "stiffness_N_per_m": 900.0}
    done = {"kind": "bond-shear", "failure_mode": "bond broke", "strength_role": "value", "peak_force_uN": 4040.0,
            "stiffness_N_per_m": 910.0, "interrupted": None, "truth": truth}
    stopped = {"kind": "bond-shear", "failure_mode": "unclear", "strength_role": "excluded", "peak_force_uN": None,
               "stiffness_N_per_m": None, "interrupted": "stopped: STOP ALL pressed", "truth": truth}
    results = [(1, SimpleNamespace(outcome="success", cause=None, test=done)),
               (2, SimpleNamespace(outcome="aborted", cause="pull: STOP ALL pressed", test=stopped))]
    report = measurement_report("bond-shear", "bond", 2, {}, results)
    assert report["attempted"] == 2 and report["tested"] == 1
    assert report["tests"][1]["interrupted"] == "stopped: STOP ALL pressed"  # (its curve is in the run folder)
    assert report["scoring"]["n"] == 1 and report["scoring"]["failure_mode_right"] == 1.0
    assert report["summary"]["failure_modes"] == {"bond broke": 1}
