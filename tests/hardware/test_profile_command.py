"""``fibrobot profile check P.toml``: a rig profile checked offline, every problem one line."""

from __future__ import annotations

from pathlib import Path

import pytest

from fibrobot_core.cli import main
from fibrobot_core.hardware.profile import builtin_profile

RIGS = Path(builtin_profile("dry-fiber")).parent


def run(argv, capsys):
    code = main(argv)
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize("name, counts", [("fibrobot2_sim.toml", "15 axes, 2 controllers, 3 keep-out zones"),
                                          ("fibrobot1_sim.toml", "15 axes, 2 controllers, 3 keep-out zones")])
def test_a_good_profile_is_ok(name, counts, capsys):
    code, out, err = run(["profile", "check", str(RIGS / name)], capsys)
    assert code == 0, err
    assert out == f"{RIGS / name}: ok ({counts})\n" and err == ""


def test_a_bad_profile_gives_each_problem_one_line_and_exit_2(tmp_path, capsys):
    text = (RIGS / "fibrobot2_sim.toml").read_text(encoding="utf-8")
    text = text.replace('"N.x" = { controller = "mcs0", channel = 0, limits = [-10000, 10000] }',
                        '"N.x" = { controller = "mcs0", channel = 0, limits = [-10000, 10000], speeed = 5 }')
    text = text.replace('manipulator = "S"', 'manipulator = "s"')
    text = text.replace("sim_unit = 1", 'sim_unit = 1\nbaudrate = "115200"')
    path = tmp_path / "P.toml"
    path.write_text(text, encoding="utf-8")
    code, out, err = run(["profile", "check", str(path)], capsys)
    assert code == 2 and out == ""
    lines = err.splitlines()
    assert len(lines) == 3, lines
    assert all(line.startswith(f"fibrobot: error: {path}: ") for line in lines), lines
    assert "speeed" in err and "'s'" in err and "baudrate" in err and "Traceback" not in err


def test_several_profiles_each_get_their_verdict(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("name = 'x'\ncontrollers = 3\n", encoding="utf-8")
    good = RIGS / "fibrobot1_sim.toml"
    code, out, err = run(["profile", "check", str(good), str(bad), str(tmp_path / "missing.toml")], capsys)
    assert code == 2
    assert out.startswith(f"{good}: ok (")
    assert f"{bad}: controllers = 3: expected a list of [[controllers]] tables" in err
    assert f"cannot read rig profile {tmp_path / 'missing.toml'}" in err


def test_profile_needs_an_action_and_a_file(capsys):
    with pytest.raises(SystemExit) as info:
        main(["profile", "check"])
    assert info.value.code == 2
    with pytest.raises(SystemExit):
        main(["profile", "lint", "P.toml"])
    assert "invalid choice" in capsys.readouterr().err
