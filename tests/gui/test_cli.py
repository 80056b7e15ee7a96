"""The `fibrobot` command: the application by default, the headless commands otherwise."""

from __future__ import annotations

import pytest

from fibrobot_gui.cli import main

pytestmark = pytest.mark.slow  # the application started in subprocesses, ~35 s


def test_commands_go_to_the_headless_core(capsys):
    assert main(["params"]) == 0
    assert "[segmentation]" in capsys.readouterr().out


def test_the_help_names_the_application_and_every_command(capsys):
    from fibrobot_core.cli.parser import COMMANDS

    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    out = capsys.readouterr().out
    assert exc.value.code == 0
    commands = out.split("commands:")[1]
    for command in ("gui", *COMMANDS):
        assert f"    {command} " in commands or f"    {command}\n" in commands, command
    assert "--screenshot" in out and "--mode" in out  # the application's own options


def test_options_before_a_command_go_with_it_or_are_refused_by_the_cli(capsys):
    from pathlib import Path

    rigs = Path(__file__).resolve().parents[2] / "fibrobot_core" / "hardware" / "rigs"
    assert main(["--rig", str(rigs / "fibrobot1_sim.toml"), "rig-check"]) == 0
    assert "Fibrobot I (simulated)" in capsys.readouterr().out
    assert main(["--screenshot", "s.png", "params"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("fibrobot: error: params does not take --screenshot s.png")
    assert "fibrobot gui" not in err  # the application's parser does not answer for a command


def test_gui_options_are_parsed_and_bad_ones_named(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["gui", "--mode", "wrong"])
    assert exc.value.code == 2 and "invalid choice" in capsys.readouterr().err


def test_no_command_opens_the_application(monkeypatch):
    seen = {}
    import fibrobot_gui.app as app

    monkeypatch.setattr(app, "run_app", lambda **kw: seen.update(kw) or 0)
    assert main([]) == 0 and seen["mode"] == "dry-fiber"
    assert main(["--sim"]) == 0
    assert main(["gui", "--mode", "bond"]) == 0 and seen["mode"] == "bond"


def test_screenshot_options_reach_the_application_and_bad_ones_are_named(monkeypatch, capsys):
    seen = {}
    import fibrobot_gui.app as app

    monkeypatch.setattr(app, "run_app", lambda **kw: seen.update(kw) or 0)
    assert main(["--sim", "--screenshot", "s.png", "--after-s", "12", "--demo", "grasp"]) == 0
    assert (seen["screenshot"], seen["after_s"], seen["demo"]) == ("s.png", 12.0, "grasp")
    assert main(["--screenshot", "s.png", "--demo", "calibration"]) == 0 and seen["demo"] == "calibration"
    assert seen["fast_sim"] is False  # the simulated rig paced unless asked otherwise
    assert main(["--sim", "--fast-sim"]) == 0 and seen["fast_sim"] is True
    for bad, words in ((["--sim", "--demo", "grasp"], "go with --screenshot"),
                       (["--sim", "--screenshot", "s.png", "--after-s", "-1"], "positive number"),
                       (["--sim", "--screenshot", "s.png", "--demo", "dance"], "invalid choice")):
        with pytest.raises(SystemExit) as exc:
            main(bad)
        assert exc.value.code == 2 and words in capsys.readouterr().err


def test_a_screenshot_of_a_grasp_is_saved_offscreen_and_the_application_exits_0(stereo_calibration, tmp_path,
                                                                               monkeypatch):
    """The README's screenshots are made this way: a fresh process, offscreen, the demo, the PNG, exit 0."""

    from PIL import Image

    out = tmp_path / "grasp.png"
    _screenshot_demo("grasp", out, stereo_calibration, tmp_path)
    image = Image.open(out)
    assert image.size == (1600, 1000) or image.size[0] >= 1600  # the default layout
    import numpy as np

    pixels = np.asarray(image.convert("RGB"))
    assert pixels.std() > 20  # not a blank window: frames, overlays, the 3D view


def test_the_calibration_demo_drives_the_wizard_to_its_results_and_saves_them_as_png(stereo_calibration, tmp_path):

    import numpy as np
    from PIL import Image

    out = tmp_path / "wizard.png"
    proc = _screenshot_demo("calibration", out, stereo_calibration, tmp_path, "--fast-sim")  # (a minute paced)
    assert "parent must be in parent hierarchy" not in proc.stderr
    pixels = np.asarray(Image.open(out).convert("RGB"))
    assert pixels.shape[1] < 1600 and pixels.std() > 20  # the wizard, not the main window


def _screenshot_demo(demo: str, out, calibration, cwd, *more):
    """``fibrobot --sim --screenshot OUT --demo DEMO`` in a fresh process, offscreen; must exit 0."""
    import os
    import subprocess
    import sys

    env = dict(os.environ, QT_QPA_PLATFORM="offscreen", VTK_DEFAULT_OPENGL_WINDOW="vtkOSOpenGLRenderWindow")
    proc = subprocess.run([sys.executable, "-m", "fibrobot_gui.cli", "--sim", "--calibration", str(calibration),
                           "--screenshot", str(out), "--demo", demo, *more], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=400)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc


def test_a_broken_rig_profile_is_named_before_any_window_opens(tmp_path, capsys, qapp):
    broken = tmp_path / "broken.toml"
    broken.write_text("[[controllers]\n", encoding="utf-8")
    assert main(["--rig", str(broken)]) == 2
    assert "broken.toml" in capsys.readouterr().err


def test_the_window_size_and_the_detect_demo_reach_the_application_and_a_bad_size_is_named(monkeypatch,
                                                                                            capsys):
    seen = {}
    import fibrobot_gui.app as app

    monkeypatch.setattr(app, "run_app", lambda **kw: seen.update(kw) or 0)
    assert main(["--screenshot", "s.png", "--window-size", "1280x800", "--demo", "detect"]) == 0
    assert seen["window_size"] == (1280, 800) and seen["demo"] == "detect"
    assert main(["--sim"]) == 0 and seen["window_size"] is None
    for bad in ("1280", "wide", "100x50", "1280x800x2"):
        with pytest.raises(SystemExit) as exc:
            main(["--window-size", bad])
        assert exc.value.code == 2 and "--window-size is WIDTHxHEIGHT" in capsys.readouterr().err
