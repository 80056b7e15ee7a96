"""Every cycle traced to its outcome (record schema 3): the chosen target's rules with their thresholds and
margins beside the hash of the parameter tree it ran with, in the record and in cycles.jsonl."""

from __future__ import annotations

import json

import pytest

from fibrobot_core.automation.record import MeasurementRecord
from fibrobot_core.automation.run_folder import RunFolder


def test_each_cycle_holds_its_rules_margins_and_its_parameter_tree(tmp_path, stereo_calibration):
    from fibrobot_core.station.station import Station

    run = RunFolder(tmp_path, "dry-fiber")
    station = Station("dry-fiber", calibration=stereo_calibration, run=run)
    try:
        results = [station.cycle() for _ in range(2)]
    finally:
        station.close()
    attempted = [r for r in results if r.outcome != "nothing"]
    assert attempted, [r.cause for r in results]
    record = MeasurementRecord(tmp_path / "record.sqlite", read_only=True)
    try:
        rows = record.rows(run.run_id)
    finally:
        record.close()
    assert len(rows) == len(attempted)
    for row, result in zip(rows, attempted):
        assert row["params_hash"] == result.params_hash
        assert (run.folder / "params" / f"{row['params_hash']}.toml").is_file()  # the tree it ran with
        rules = json.loads(row["rules"])
        assert rules == result.rules and all(r["passed"] for r in rules)  # the chosen target passed them all
        with_threshold = [r for r in rules if "threshold" in r]
        assert {"certainty", "length"} <= {r["name"] for r in with_threshold}
        for r in with_threshold:  # each: its value, threshold, side and the slack between them
            side = 1 if r["at_least"] else -1
            assert r["slack"] == pytest.approx(side * (r["value"] - r["threshold"]), abs=2e-3)
            assert r["slack"] >= 0
    lines = [json.loads(line) for line in (run.folder / "cycles.jsonl").read_text().splitlines()]
    judged = [c for c in lines if c["outcome"] != "nothing"]
    assert [c["rules"] for c in judged] == [r.rules for r in attempted]
