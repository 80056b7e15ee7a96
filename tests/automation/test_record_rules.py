"""fibrobot record rules: outcomes against the rules' margins, on a record whose cycles ran with a known bad
threshold -- the bond's d_p at 20 µm where a grasp point nearer the bond than 100 µm fails (the jaws close on
the bond's other fiber), besides failures of other causes -- and recovering it."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from fibrobot_core.analysis.rule_outcomes import rule_outcomes
from fibrobot_core.automation.cycle_types import CycleResult
from fibrobot_core.automation.record import MeasurementRecord
from fibrobot_core.cli import main

TRUE_D_P_UM = 100.0
RAN_WITH_D_P_UM = 20.0


def _rules(d_p: float, clearance: float) -> list[dict]:
    return [{"name": "bond_distance", "passed": True, "value": d_p, "unit": "µm", "threshold": RAN_WITH_D_P_UM,
             "at_least": True, "slack": d_p - RAN_WITH_D_P_UM},
            {"name": "clearance", "passed": True, "value": clearance, "unit": "µm", "threshold": 150.0,
             "at_least": True, "slack": clearance - 150.0}]


def _bad_threshold_record(path, n: int = 200, seed: int = 3):
    rng = np.random.default_rng(seed)
    record = MeasurementRecord(path)
    run = record.start_run(mode="bond", rig="test")
    outcomes = []
    for k in range(n):
        d_p = float(rng.uniform(RAN_WITH_D_P_UM, 400.0))
        clearance = float(rng.uniform(150.0, 600.0))  # a rule with nothing to do with the failures
        failed = d_p < TRUE_D_P_UM or rng.random() < 0.1  # and one cycle in ten fails of another cause
        result = CycleResult("bond", "failure" if failed else "success", "bond did not break" if failed else None,
                             rules=_rules(d_p, clearance), params_hash="0123456789ab")
        record.add(run, k + 1, result)
        outcomes.append((d_p, failed))
    record.close()
    return outcomes


def test_the_bad_threshold_is_recovered_and_the_innocent_rule_left(tmp_path):
    outcomes = _bad_threshold_record(tmp_path / "r.sqlite")
    record = MeasurementRecord(tmp_path / "r.sqlite", read_only=True)
    try:
        advice = {a.rule: a for a in rule_outcomes(record.rows())}
    finally:
        record.close()
    d_p = advice["bond_distance"]
    assert d_p.cycles == 200 and d_p.threshold == RAN_WITH_D_P_UM and d_p.at_least
    assert d_p.suggested == pytest.approx(TRUE_D_P_UM, abs=10.0)  # within the spacing of 200 samples
    too_near = sum(1 for value, _failed in outcomes if value < TRUE_D_P_UM)  # every one of them failed
    assert d_p.failures_excluded >= 0.9 * too_near and d_p.successes_excluded <= 3
    # the thinnest margins fail, the widest succeed (mostly)
    assert d_p.bins[0].success_rate < 0.3 and d_p.bins[-1].success_rate > 0.7
    assert d_p.j > 0.6 and advice["clearance"].j < 0.3  # the failures point to d_p, not to the clearance


def test_the_command_prints_writes_csv_and_json_and_refuses_an_old_record(tmp_path, capsys):
    path = tmp_path / "r.sqlite"
    _bad_threshold_record(path)
    out_csv, out_json = tmp_path / "rules.csv", tmp_path / "rules.json"
    assert main(["record", "rules", str(path), "--csv", str(out_csv), "--json", str(out_json)]) == 0
    printed = capsys.readouterr().out
    assert "bond_distance (value >= 20 µm): 200 cycles" in printed and "would have excluded" in printed
    assert "the failures point most to bond_distance" in printed
    rows = list(csv.DictReader(out_csv.open()))
    assert {r["rule"] for r in rows} == {"bond_distance", "clearance"} and len(rows) == 10
    doc = json.loads(out_json.read_text())
    bond = next(r for r in doc["rules"] if r["rule"] == "bond_distance")
    assert abs(bond["suggested_threshold"] - TRUE_D_P_UM) <= 10.0
    assert main(["record", "rules", str(path), "--run", "7"]) == 2  # no such run
    assert "holds no run 7" in capsys.readouterr().err


def test_a_record_with_no_rule_margins_says_so(tmp_path, capsys):
    record = MeasurementRecord(tmp_path / "r.sqlite")
    run = record.start_run(mode="wet")
    record.add(run, 1, CycleResult("wet", "success", None))  # no rules recorded
    record.close()
    assert main(["record", "rules", str(tmp_path / "r.sqlite")]) == 1
    assert "nothing to analyse" in capsys.readouterr().err
