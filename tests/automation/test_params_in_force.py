"""A cycle runs with the station's parameter tree, and its record says which: a changed bond rule
changes the cycle's decision; each result carries the tree's hash, the run folder holds the tree
(params/<hash>.toml), and the replay re-makes each decision with the tree it was made with."""

from __future__ import annotations

import json

from fibrobot_core.automation.run_folder import RunFolder, replay_run
from fibrobot_core.automation.run_params import RunParams, params_hash
from fibrobot_core.grasp.bond import BondGraspParams
from fibrobot_core.params import load_params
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


def test_the_hash_is_of_the_values():
    assert params_hash(RunParams()) == params_hash(RunParams()) and len(params_hash(RunParams())) == 12
    assert params_hash(RunParams(grasp_bond=BondGraspParams(d_a_um=499.0))) != params_hash(RunParams())
