"""The parameters panel: every set of the tree (vision, the grasp rules of each mode, the 3D
reconstruction, the motion), editable with units and ranges; Apply; presets and files."""

from __future__ import annotations

import dataclasses

import pytest

from fibrobot_core.analysis.params import VisionParams
from fibrobot_core.automation.motion import MotionParams
from fibrobot_core.automation.run_params import RunParams
from fibrobot_core.grasp.bond import BondGraspParams
from fibrobot_core.params import load_params


@pytest.fixture
def panel(qtbot, tmp_path):
    from fibrobot_gui.widgets.parameters_panel import ParametersPanel

    p = ParametersPanel(RunParams, presets_dir=tmp_path / "presets")
    qtbot.addWidget(p)
    return p


def test_every_set_and_field_is_shown_with_its_unit_and_range(panel):
    tables = [f.name for f in dataclasses.fields(RunParams)]
    assert {"grasp_wet", "grasp_dry", "grasp_bond", "stereo", "motion"} <= set(tables)
    shown = {panel.tree.topLevelItem(k).text(0) for k in range(panel.tree.topLevelItemCount())}
    assert shown == set(tables)
    for table in tables:
        for f in dataclasses.fields(type(getattr(RunParams(), table))):
            assert (table, f.name) in panel.editors
    bond = next(panel.tree.topLevelItem(k) for k in range(panel.tree.topLevelItemCount())
                if panel.tree.topLevelItem(k).text(0) == "grasp_bond")
    d_p = next(bond.child(k) for k in range(bond.childCount()) if bond.child(k).text(0) == "d_p_um")
    assert d_p.text(2) == "µm" and d_p.text(3) == "0 .. 10000" and "Table V" in d_p.toolTip(0)
    assert panel.current() == RunParams()


def test_apply_emits_the_edited_tree_and_refuses_a_bad_one(panel, qtbot):
    panel.editors[("grasp_bond", "d_p_um")].setValue(150.0)
    panel.editors[("motion", "lift_um")].setValue(400.0)
    panel.editors[("stereo", "k_um")].setValue(60.0)
    with qtbot.waitSignal(panel.applied) as got:
        applied = panel.apply()
    assert got.args[0] == applied and isinstance(applied, RunParams)
    assert applied.grasp_bond.d_p_um == 150.0 and applied.motion.lift_um == 400.0 and applied.stereo.k_um == 60.0
    panel.editors[("grasp_dry", "e_min_um")].setValue(5000.0)  # beyond e_max: the cross-field check
    assert panel.apply() is None and "grasp_dry.e_min_um" in panel.message.text()


def test_a_file_round_trips_and_a_partial_view_keeps_the_rest(panel, tmp_path):
    panel.editors[("grasp_wet", "l_min_um")].setValue(450.0)
    panel.editors[("motion", "pull_um")].setValue(350.0)
    tree = panel.current()
    panel.save(str(tmp_path / "p.toml"))
    assert load_params(RunParams, tmp_path / "p.toml") == tree
    panel.reset()
    assert panel.current() == RunParams()
    panel.load(str(tmp_path / "p.toml"))
    assert panel.current() == tree
    panel.show_params(VisionParams(grasp_bond=BondGraspParams(d_s_um=400.0)))  # (an imaging profile's tables)
    assert panel.current().grasp_bond.d_s_um == 400.0 and panel.current().motion == tree.motion


def test_presets_load_and_save(panel, tmp_path):
    names = [panel.preset.itemText(k) for k in range(panel.preset.count())]
    assert {"bond-table-v", "dry-sg1730m", "wet-sg06ex"} <= set(names)
    panel.load_preset("wet-sg06ex")
    assert panel.current().grasp_wet.l_min_um == 400.0 and "not applied" in panel.message.text()
    panel.editors[("motion", "approach_speed_um_s")].setValue(800.0)
    path = panel.save_preset("lab-wet")
    assert path == tmp_path / "presets" / "lab-wet.toml" and path.is_file()
    assert "lab-wet" in [panel.preset.itemText(k) for k in range(panel.preset.count())]
    panel.reset()
    panel.load_preset("lab-wet")
    assert panel.current().motion == dataclasses.replace(MotionParams(), approach_speed_um_s=800.0)
    assert panel.save_preset("../escape") is None and "preset name" in panel.message.text()


def test_the_window_starts_with_the_stations_tree_and_a_cycle_runs_with_the_applied_one(open_window, qtbot,
                                                                                        catch):
    from fibrobot_core.automation.presets import load_run_params
    from fibrobot_core.automation.run_params import params_hash

    start = load_run_params(preset="dry-sg1730m")
    start = dataclasses.replace(start, motion=dataclasses.replace(start.motion, lift_um=350.0))
    window = open_window(301, run_params=start)  # (fibrobot --preset dry-sg1730m --params ...)
    station = window.session.station
    assert station.vision_params == start
    qtbot.waitUntil(lambda: window.parameters.current() == start, timeout=5000)  # shown on opening
    window.parameters.editors[("grasp_dry", "l_min_um")].setValue(20000.0)  # no fiber is that long
    window.parameters.editors[("grasp_dry", "e_max_um")].setValue(20000.0)
    applied = window.parameters.apply()
    assert station.vision_params is applied and station.params.lift_um == 350.0
    with catch(window.session.finished, 120000) as got:
        window.controls.auto_button.click()
    result = got.args[0]
    assert result.outcome == "nothing" and result.params_hash == params_hash(applied)
    assert (station.run.folder / "params" / f"{params_hash(applied)}.toml").is_file()


def test_the_application_refuses_a_bad_preset_before_the_window(capsys, tmp_path):
    from fibrobot_gui.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["--preset", "nope", "--data-dir", str(tmp_path)])
    assert exc.value.code == 2 and "no preset named 'nope'" in capsys.readouterr().err
