"""Exit statuses that mean something: one table (fibrobot_core.cli.common.Exit, docs/cli.md),
invalid counts refused before anything runs, nothing-to-do said as such, reports never lost."""

from __future__ import annotations

import re

import pytest

from fibrobot_core.automation.run_folder import RunFolder
from fibrobot_core.cli import main
from fibrobot_core.cli.common import Exit, exit_status
from fibrobot_core.errors import BadInputError, CommTimeout, Disconnected, LimitError, ParameterError
from fibrobot_core.hardware.profile import builtin_profile, load_profile
from tests.conftest import ROOT, SAMPLE_IMAGE


def status(argv, capsys):
    """The exit status of ``fibrobot ARGV`` (argparse's usage errors included) and its standard error."""
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    return code, capsys.readouterr().err


def test_the_one_table():
    assert [(e.name, int(e)) for e in Exit] == [("DONE", 0), ("NOT_MET", 1), ("BAD_INPUT", 2), ("DEVICE_FAULT", 3),
                                                ("INTERRUPTED", 130)]
    assert exit_status(KeyboardInterrupt()) == Exit.INTERRUPTED
    for device in (CommTimeout("x"), Disconnected("x")):
        assert exit_status(device) == Exit.DEVICE_FAULT
    for bad in (BadInputError("x"), ParameterError("x"), LimitError("x")):
        assert exit_status(bad) == Exit.BAD_INPUT


def test_the_table_is_documented_with_every_command():
    text = (ROOT / "docs" / "cli.md").read_text(encoding="utf-8")
    section = text[text.index("## Errors and exit statuses"):text.index("## JSON documents")]
    for e in Exit:
        assert re.search(rf"^\| {int(e)} \|", section, re.MULTILINE), f"status {int(e)} is not in the table"
    from fibrobot_core.cli.parser import COMMANDS

    for command in [*COMMANDS, "gui"]:
        assert re.search(rf"^\| `{command}` \|", section, re.MULTILINE), f"{command} has no row"


@pytest.mark.parametrize("argv", [
    ["autograsp", "--sim", "--mode", "wet", "--trials", "0"],
    ["autograsp", "--sim", "--mode", "wet", "--trials", "-3"],
    ["autograsp", "--sim", "--mode", "wet", "--trials", "two"],
    ["autograsp", "--sim", "--mode", "wet", "--trials", "1", "--seed", "-1"],
    ["autograsp", "--sim", "--until-success", "0"],
    ["autograsp", "--sim", "--max-attempts", "two"],
    ["sim-scene", "--out", "OUT", "--seed", "-5"],
    ["calibrate", "--sim", "--seed", "-1"],
    ["sim-serve", "--port", "70000"],
    ["sim-serve", "--port", "-1"],
    ["record", "summary", "R.sqlite", "--run", "0"],
], ids=" ".join)
def test_invalid_counts_seeds_and_ports_are_refused_before_anything_runs(argv, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, err = status([a.replace("OUT", str(tmp_path / "out")) for a in argv], capsys)
    assert code == Exit.BAD_INPUT
    assert "Traceback" not in err and err.strip().splitlines()[-1].startswith("fibrobot")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fibrobot-data"] or list(tmp_path.iterdir()) == []


def _run_without_frames(base):
    profile = load_profile(builtin_profile("wet"))
    run = RunFolder(base, "wet")
    run.write_setup(profile=profile, calibrations={}, params={}, mode="wet")
    run.event({"event": "note"})
    run.close()
    return run.folder


def test_replay_with_nothing_to_replay_says_so_and_exits_1(tmp_path, capsys):
    folder = _run_without_frames(tmp_path)
    code, err = status(["replay", str(folder)], capsys)
    assert code == Exit.NOT_MET
    assert err.count("\n") == 1 and "nothing to replay" in err and "no detection frames" in err


def test_replay_of_a_folder_that_is_not_a_run_is_bad_input(tmp_path, capsys):
    code, err = status(["replay", str(tmp_path)], capsys)
    assert code == Exit.BAD_INPUT and "run description" in err and err.count("\n") == 1


@pytest.mark.parametrize("where", ["folder", "under a file"])
def test_autograsp_refuses_a_report_it_could_not_write_before_the_session(where, tmp_path, capsys):
    (tmp_path / "plain").write_text("x")
    target = tmp_path if where == "folder" else tmp_path / "plain" / "report.json"
    code, err = status(["autograsp", "--sim", "--mode", "wet", "--trials", "1", "--run-dir", str(tmp_path / "runs"),
                        "--json", str(target)], capsys)
    assert code == Exit.BAD_INPUT and "--json" in err and err.count("\n") == 1
    assert not (tmp_path / "runs").exists()  # refused before the session: no run, no record


def test_autograsp_into_a_folder_whose_record_is_not_one_is_one_line(tmp_path, capsys):
    runs = tmp_path / "runs"
    runs.mkdir()
    (runs / "record.sqlite").write_text("my notes")
    code, err = status(["autograsp", "--sim", "--mode", "wet", "--trials", "1", "--run-dir", str(runs)], capsys)
    assert code == Exit.BAD_INPUT and "not a Fibrobot record" in err and err.count("\n") == 1
    assert sorted(p.name for p in runs.iterdir()) == ["record.sqlite"]


def test_a_device_that_cannot_be_opened_is_a_device_fault(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\nlayout = "top"\n[optics]\nenabled = false\n'
                   '[[cameras]]\nname = "top"\nsource = "replay"\npath = "frames/*.png"\n'
                   '[[controllers]]\nname = "c"\nurl = "socket://127.0.0.1:1"\n')
    code, err = status(["rig-check", "--rig", str(bad)], capsys)
    assert code == Exit.DEVICE_FAULT and "cannot open socket://127.0.0.1:1" in err


@pytest.mark.parametrize("argv, expected", [
    (["analyze", str(SAMPLE_IMAGE), "--um-per-px", "4.49"], Exit.DONE),
    (["analyze", "missing.png", "--um-per-px", "4.49"], Exit.BAD_INPUT),
    (["analyze", str(SAMPLE_IMAGE)], Exit.BAD_INPUT),
    (["params"], Exit.DONE),
    (["record", "summary", "missing.sqlite"], Exit.BAD_INPUT),
    (["replay", "missing"], Exit.BAD_INPUT),
    (["evaluate", str(SAMPLE_IMAGE), "--truth", "missing.csv", "--um-per-px", "4.49"], Exit.BAD_INPUT),
    (["nonsense"], Exit.BAD_INPUT),
], ids=lambda v: " ".join(v) if isinstance(v, list) else str(int(v)))
def test_statuses_per_command(argv, expected, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, err = status(argv, capsys)
    assert code == expected, err
    if expected != Exit.DONE:
        assert "Traceback" not in err and err.strip()


def test_calibrate_refuses_a_report_it_could_not_write_before_it_moves(tmp_path, capsys):
    code, err = status(["calibrate", "--sim", "--manipulator", "N", "--out", str(tmp_path / "store"),
                        "--json", str(tmp_path)], capsys)
    assert code == Exit.BAD_INPUT and "--json" in err and "is a folder" in err
    assert not (tmp_path / "store").exists()


def test_an_evaluation_report_that_cannot_be_written_is_refused_first(tmp_path, capsys):
    truth = tmp_path / "op.csv"
    truth.write_text("image,u1,v1,u2,v2\n")
    (tmp_path / "plain").write_text("x")
    code, err = status(["evaluate", str(SAMPLE_IMAGE), "--truth", str(truth), "--um-per-px", "4.49",
                        "--json", str(tmp_path / "plain" / "e.json")], capsys)
    assert code == Exit.BAD_INPUT and "is a file, not a folder" in err


def test_autograsp_refused_by_its_calibration_leaves_no_empty_run_folder(tmp_path, capsys):
    runs = tmp_path / "runs"
    code, err = status(["autograsp", "--sim", "--mode", "wet", "--trials", "1", "--run-dir", str(runs),
                        "--calibration", str(tmp_path / "nonexistent")], capsys)
    assert code == Exit.BAD_INPUT and "nonexistent" in err
    assert not runs.exists() or [p for p in runs.iterdir() if p.is_dir()] == []
