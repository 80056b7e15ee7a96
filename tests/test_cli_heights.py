"""``fibrobot touch-down`` and ``fibrobot autofocus``: JSON results, exit codes, bad input in one line."""

from __future__ import annotations

import json

from fibrobot_core.cli import main


def test_touch_down_writes_each_jaws_glass_height(tmp_path, capsys, stereo_calibration):
    out = tmp_path / "td.json"
    status = main(["touch-down", "--sim", "--manipulators", "N", "--json", str(out), "--data-dir",
                   str(tmp_path / "data"), "--calibration", str(stereo_calibration)])
    assert status == 0
    doc = json.loads(out.read_text())
    assert doc["schema_version"] == 1 and list(doc["manipulators"]) == ["N"]
    n = doc["manipulators"]["N"]
    assert abs(n["contact_um"][2] - (-150.0)) < 5.0  # the simulated glass: MOUNTS z 300, the tip 150 below
    assert n["measured_at"].endswith("Z")


def test_touch_down_without_sim_on_the_simulated_profile_is_bad_input(tmp_path, capsys):
    assert main(["touch-down", "--data-dir", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--sim" in err[0]


def test_autofocus_refuses_a_zoom_outside_the_optics(tmp_path, capsys, stereo_calibration):
    assert main(["autofocus", "--sim", "--zooms", "9", "--data-dir", str(tmp_path), "--calibration",
                 str(stereo_calibration)]) == 2
    assert "outside the optics" in capsys.readouterr().err
