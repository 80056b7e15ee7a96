"""The `fibrobot` command: the application by default, the headless commands otherwise."""

from __future__ import annotations

import pytest

from fibrobot_gui.cli import main


def test_commands_go_to_the_headless_core(capsys):
    assert main(["params"]) == 0
    assert "[segmentation]" in capsys.readouterr().out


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
