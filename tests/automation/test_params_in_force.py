"""A cycle runs with the station's parameter tree, and its record says which: a changed bond rule
changes the cycle's decision; each result carries the tree's hash, the run folder holds the tree
(params/<hash>.toml), and the replay re-makes each decision with the tree it was made with."""

from __future__ import annotations

import json

from fibrobot_core.automation.run_folder import RunFolder, replay_run
from fibrobot_core.automation.run_params import RunParams, params_hash
from fibrobot_core.grasp.bond import BondGraspParams
from fibrobot_core.params import load_params, save_params
from fibrobot_core.station.station import Station


def test_a_changed_bond_rule_changes_the_cycle_and_the_record_holds_the_set(stereo_calibration, tmp_path):
    strict = RunParams(grasp_bond=BondGraspParams(d_p_um=2000.0))  # no bond of a scene has such long arms
    run = RunFolder(tmp_path / "runs", "bond")
    station = Station("bond", calibration=stereo_calibration, run=run, run_params=strict)
    try:
        assert station.vision_params is strict and station.params is strict.motion
        station.new_sample(105)  # a bond the default rules grasp (tests/automation/test_sequences.py)
        first = station.cycle(105)
        assert first.outcome == "nothing" and first.graspable == 0, first.cause
        assert first.params_hash == params_hash(strict)
        station.vision_params = RunParams()  # the defaults again (the panel's Apply)
        station.new_sample(105)
        second = station.cycle(105)
        assert second.outcome == "success", second.cause
        assert second.params_hash == params_hash(RunParams()) != first.params_hash
    finally:
        station.close()
        run.close()
    folder = run.folder
    for result, tree in ((first, strict), (second, RunParams())):
        assert load_params(RunParams, folder / "params" / f"{result.params_hash}.toml") == tree
    cycles = [json.loads(line) for line in (folder / "cycles.jsonl").read_text().splitlines()]
    assert [c["params_hash"] for c in cycles] == [first.params_hash, second.params_hash]
    setup = json.loads((folder / "params.json").read_text())
    assert setup["hash"] == first.params_hash and setup["vision"]["grasp_bond"]["d_p_um"] == 2000.0
    # the replay judges each cycle's frames with its own rules: nothing graspable under the strict ones
    rows = {r["cycle"]: r for r in replay_run(folder)}
    assert rows[1]["replayed"][1] == 0 and tuple(rows[1]["logged"]) == tuple(rows[1]["replayed"])
    assert rows[2]["replayed"][1] >= 1 and rows[2]["chosen_graspable_again"]
    # what the defaults would have decided on the first cycle's frames (fibrobot replay --params)
    what_if = {r["cycle"]: r for r in replay_run(folder, RunParams())}
    assert what_if[1]["replayed"][1] >= 1
    from fibrobot_core.cli import main

    assert main(["replay", str(folder)]) == 0
    save_params(strict, folder.parent / "strict.toml")
    assert main(["replay", str(folder), "--params", str(folder.parent / "strict.toml")]) == 1  # cycle 2 differs


def test_the_hash_is_of_the_values():
    assert params_hash(RunParams()) == params_hash(RunParams()) and len(params_hash(RunParams())) == 12
    assert params_hash(RunParams(grasp_bond=BondGraspParams(d_a_um=499.0))) != params_hash(RunParams())


def test_the_motion_table_shapes_the_plan():
    import dataclasses

    import numpy as np
    import pytest

    from fibrobot_core.automation.cycle_geometry import make_plan
    from fibrobot_core.automation.motion import MotionParams

    class Frames:
        @staticmethod
        def command_for_tip(g, tip):
            return np.asarray(tip, dtype=float)

    class Checker:
        @staticmethod
        def glass_safe_position(g, c):
            return c + np.array([0.0, 0.0, 1000.0])

    tips = {"N": np.zeros(3), "S": np.array([0.0, 600.0, 0.0]), "W": np.array([-400.0, 300.0, 0.0])}
    p = dataclasses.replace(MotionParams(), pull_um=400.0, pull_speed_um_s=150.0, pull_direction_deg=30.0,
                            final_approach_um=80.0, final_speed_um_s=50.0)
    phases = {ph.name: ph for ph in make_plan(Frames(), Checker(), p, "bond", tips).phases}
    pulled = phases["pull"].targets["W"] - tips["W"]
    assert pulled == pytest.approx([400.0 * np.sin(np.radians(30)), -400.0 * np.cos(np.radians(30)), 0.0])
    assert phases["pull"].speed_um_s == 150.0 and phases["final descent"].speed_um_s == 50.0
    assert phases["descend"].targets["N"][2] == pytest.approx(80.0)
    lift = dataclasses.replace(MotionParams(), lift_um=450.0, lift_speed_um_s=600.0)
    phases = {ph.name: ph for ph in make_plan(Frames(), Checker(), lift, "fiber", tips).phases}
    assert phases["lift"].targets["S"][2] == pytest.approx(450.0) and phases["lift"].speed_um_s == 600.0
    straight = {ph.name: ph for ph in make_plan(Frames(), Checker(), MotionParams(), "bond", tips).phases}
    assert straight["pull"].targets["W"] - tips["W"] == pytest.approx([0.0, -300.0, 0.0])  # the default: as before


def test_the_record_keeps_each_objects_params_hash_and_reads_an_older_record(tmp_path):
    import sqlite3

    from fibrobot_core.automation.cycle_types import CycleResult
    from fibrobot_core.automation.record import CSV_COLUMNS, MeasurementRecord

    r = MeasurementRecord(tmp_path / "record.sqlite")
    run = r.start_run(mode="bond", folder="f")
    r.add(run, 1, CycleResult("bond", "failure", "x", params_hash="0123456789ab"))
    assert r.rows()[0]["params_hash"] == "0123456789ab"
    r.export_csv(tmp_path / "out.csv")
    lines = (tmp_path / "out.csv").read_text().splitlines()
    assert lines[0].endswith(",params_hash") and lines[1].endswith(",0123456789ab")
    assert "params_hash" in CSV_COLUMNS
    r.close()
    # a version-2 record (no such column) still exports, read as it is
    old = tmp_path / "old.sqlite"
    r = MeasurementRecord(old)
    r.add(r.start_run(mode="bond", folder="f"), 1, CycleResult("bond", "failure", "x"))
    r.close()
    db = sqlite3.connect(old)
    db.execute("ALTER TABLE handled DROP COLUMN params_hash")
    db.execute("PRAGMA user_version = 2")
    db.commit()
    db.close()
    ro = MeasurementRecord(old, read_only=True)
    assert ro.export_csv(tmp_path / "old.csv") == 1 and ro.schema_version == 2
    ro.close()


def test_touch_down_and_autofocus_take_the_stations_tree(dry_rig, monkeypatch):
    import dataclasses

    import pytest

    from fibrobot_core.automation.autofocus import AutofocusParams
    from fibrobot_core.automation.touch_down import TouchDownParams
    from fibrobot_core.errors import FibrobotError
    from fibrobot_core.station import heights

    seen = {}

    def touch_down(*args, params=None, **kwargs):
        seen["touch_down"] = params
        raise FibrobotError("seen")

    class Autofocus:
        def __init__(self, optics, cameras, clock, params=None, **kwargs):
            seen["autofocus"] = params
            raise FibrobotError("seen")

    monkeypatch.setattr(heights, "touch_down", touch_down)
    monkeypatch.setattr(heights, "Autofocus", Autofocus)
    tree = dataclasses.replace(dry_rig.vision_params, touch_down=TouchDownParams(speed_um_s=5.0),
                               autofocus=AutofocusParams(coarse_points=31))
    dry_rig.vision_params = tree
    with pytest.raises(FibrobotError, match="seen"):
        dry_rig.touch_down(["N"])
    assert seen["touch_down"] == tree.touch_down
    with pytest.raises(FibrobotError, match="seen"):
        dry_rig.autofocus()
    assert seen["autofocus"] == tree.autofocus
