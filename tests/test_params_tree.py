"""The whole parameter tree (RunParams): TOML round trip of every set, presets (named TOML files,
shipped and the lab's), `fibrobot params` and `--preset` / `--params` on the commands."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from fibrobot_core.automation.motion import MotionParams
from fibrobot_core.automation.presets import differences, load_run_params, preset_files, save_preset
from fibrobot_core.automation.run_params import RunParams, params_hash
from fibrobot_core.cli import main
from fibrobot_core.errors import ParameterError
from fibrobot_core.grasp.bond import BondGraspParams
from fibrobot_core.grasp.params import DryGraspParams, WetGraspParams
from fibrobot_core.params import describe, load_params, save_params
from fibrobot_core.stereo.params import StereoParams


def _odd(value, row):
    """A value of the field's type inside its range, other than the default."""
    if row.get("choices"):
        return next(c for c in row["choices"] if c != value)
    if isinstance(value, bool):
        return not value
    lo, hi = row.get("min"), row.get("max")
    new = (lo + hi) / 2 if lo is not None and hi is not None else value + 1
    if isinstance(value, int):
        new = int(new)
    return new if new != value else (hi if hi is not None else value + 1)


def test_every_set_round_trips_through_toml_with_every_field_changed(tmp_path):
    from fibrobot_core.params import params_from_mapping, params_to_mapping

    tree = RunParams()
    changed, kept = {}, []
    for table in dataclasses.fields(RunParams):
        section = getattr(tree, table.name)
        values = params_to_mapping(section)
        for row in describe(type(section)):
            trial = {**values, row["name"]: _odd(values[row["name"]], row)}
            try:  # (a cross-field rule may refuse one change alone: e_min <= e_max, the jaw band)
                params_from_mapping(type(section), trial, table.name)
                values = trial
            except ParameterError:
                kept.append(f"{table.name}.{row['name']}")
        changed[table.name] = params_from_mapping(type(section), values, table.name)
    assert len(kept) < 10, kept
    odd = RunParams(**changed)
    assert all(getattr(odd, t) != getattr(tree, t) for t in changed)
    save_params(odd, tmp_path / "odd.toml")
    assert load_params(RunParams, tmp_path / "odd.toml") == odd
    assert params_hash(load_params(RunParams, tmp_path / "odd.toml")) == params_hash(odd) != params_hash(tree)


def test_every_field_has_a_unit_a_meaning_and_a_range():
    for table in dataclasses.fields(RunParams):
        for row in describe(type(getattr(RunParams(), table.name))):
            assert row["doc"] and "unit" in row, (table.name, row["name"])
            if isinstance(row["default"], (int, float)) and not isinstance(row["default"], bool):
                assert row["min"] is not None and row["max"] is not None, (table.name, row["name"])


def test_the_dry_rules_have_defaults_of_their_own():
    dry, wet = DryGraspParams(), WetGraspParams()
    assert (dry.l_min_um, dry.jaw_clearance_um, dry.e_max_um) != (wet.l_min_um, wet.jaw_clearance_um, wet.e_max_um)
    assert dry.l_min_um == 550.0 and dry.jaw_clearance_um == 250.0  # the SG-1730-M's 250 µm jaws
    assert "Table V" in next(r["doc"] for r in describe(DryGraspParams) if r["name"] == "theta_min_deg")
    with pytest.raises(ParameterError, match="grasp_dry.e_min_um"):
        load_run_params_from({"grasp_dry": {"e_min_um": 900.0, "e_max_um": 800.0}})


def load_run_params_from(mapping):
    from fibrobot_core.params import params_from_mapping

    return params_from_mapping(RunParams, mapping)


def test_every_shipped_preset_loads_and_changes_what_it_says():
    presets = preset_files()
    assert {"bond-table-v", "dry-sg1730m", "dry-hardwood-sg1730m", "wet-sg06ex"} <= set(presets)
    for name in presets:
        load_run_params(preset=name)  # valid
    bond = load_run_params(preset="bond-table-v")
    assert bond.grasp_bond == BondGraspParams() and bond.segmentation.global_threshold == 30
    hardwood = load_run_params(preset="dry-hardwood-sg1730m")
    assert differences(hardwood) == {"skeleton": {"max_fiber_width_um": 30.0},
                                     "grasp_dry": {"e_max_um": 400.0, "l_min_um": 300.0}}


def test_a_file_lies_over_a_preset_and_the_labs_preset_wins(tmp_path):
    (tmp_path / "over.toml").write_text("[grasp_bond]\nd_a_um = 450.0\n[motion]\nlift_um = 500.0\n")
    tree = load_run_params(tmp_path / "over.toml", "dry-hardwood-sg1730m")
    assert tree.grasp_bond.d_a_um == 450.0 and tree.motion.lift_um == 500.0
    assert tree.grasp_dry.l_min_um == 300.0  # the preset's, kept
    lab = tmp_path / "presets"
    save_preset(RunParams(motion=MotionParams(pull_um=123.0)), "wet-sg06ex", lab)
    assert load_run_params(preset="wet-sg06ex", lab_dir=lab).motion.pull_um == 123.0
    with pytest.raises(ParameterError, match="no preset named 'nope'.*bond-table-v"):
        load_run_params(preset="nope")
    (tmp_path / "bad.toml").write_text("[grasp_bond]\nd_p_um = -1\n")
    with pytest.raises(ParameterError, match="bad.toml.*grasp_bond.d_p_um"):
        load_run_params(tmp_path / "bad.toml", "bond-table-v")


def test_fibrobot_params_lists_writes_and_starts_from_a_preset(tmp_path, capsys):
    assert main(["params", "--data-dir", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    for table in ("[grasp_wet]", "[grasp_dry]", "[grasp_bond]", "[stereo]", "[motion]"):
        assert table in out
    assert "[µm]; 0 .. 10000" in out and f"hash {params_hash(RunParams())}" in out
    out_file = tmp_path / "p.toml"
    assert main(["params", "--preset", "dry-hardwood-sg1730m", "--out", str(out_file), "--data-dir",
                 str(tmp_path)]) == 0
    assert load_params(RunParams, out_file) == load_run_params(preset="dry-hardwood-sg1730m")
    assert main(["params", "--presets", "--data-dir", str(tmp_path)]) == 0
    listed = capsys.readouterr().out
    assert "bond-table-v\t" in listed and "Table V" in listed
    assert main(["params", "--preset", "nope", "--data-dir", str(tmp_path)]) == 2
    assert "no preset named 'nope'" in capsys.readouterr().err


def test_autograsp_refuses_a_bad_preset_before_opening_anything(tmp_path, capsys):
    code = main(["autograsp", "--sim", "--mode", "bond", "--trials", "1", "--preset", "nope",
                 "--data-dir", str(tmp_path), "--run-dir", str(tmp_path / "runs")])
    assert code == 2 and "no preset named 'nope'" in capsys.readouterr().err
    assert not (tmp_path / "runs").exists()


def test_the_stereo_analysis_takes_params(tmp_path, capsys):
    from fibrobot_core.sim.sample_mix import make_scene
    from fibrobot_core.station.bench import open_bench
    from fibrobot_core.vision.frames import write_png

    bench = open_bench(zoom=2, seed=0, scene=make_scene("bond", 0))
    try:
        cams = bench.simulation.cameras
        names = []
        for k, c in enumerate(cams):
            names.append(str(tmp_path / f"view{k + 1}.png"))
            write_png(names[-1], c.grab().image)
        (tmp_path / "m.json").write_text(json.dumps({f"P{k + 1}": np.asarray(c.geometry.P).tolist()
                                                     for k, c in enumerate(cams)}))
    finally:
        bench.close()
    (tmp_path / "strict.toml").write_text("[grasp_bond]\nd_p_um = 2000.0\n")

    def graspable(*extra):
        out = tmp_path / "out.json"
        assert main(["analyze", *names, "--mode", "bond", "--camera-matrices", str(tmp_path / "m.json"),
                     "--json", str(out), "--data-dir", str(tmp_path), *extra]) == 0
        objects = json.loads(out.read_text())["pairs"][0]["objects"]
        return [o for o in objects if o["class"] == "bond" and o["reason"] is None]

    assert graspable()
    assert not graspable("--params", str(tmp_path / "strict.toml"))
    assert graspable("--preset", "bond-table-v")


def test_stereo_params_keywords_are_the_reconstructions():
    import inspect

    from fibrobot_core.stereo.reconstruct import reconstruct_curve

    names = set(inspect.signature(reconstruct_curve).parameters)
    assert set(StereoParams().keywords()) <= names
