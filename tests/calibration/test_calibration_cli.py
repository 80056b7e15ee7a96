"""--calibration on the commands: one that cannot be used is refused with exit 2 and one line, never
replaced by a new calibration (issue 19: /nonexistent or one at another zoom silently recalibrated and
exited 0; a damaged N file made stereo analyze use S's frame)."""

from __future__ import annotations

import pytest

from fibrobot_core.cli import main
from tests.calibration.edited_store import edited_store
from tests.conftest import SAMPLE_IMAGE

PAIR = [str(SAMPLE_IMAGE), str(SAMPLE_IMAGE)]


def _at_3x(doc):
    doc["zoom"] = 3.0


def _swapped(doc):
    doc["cameras"].reverse()


def _one_line(err: str) -> str:
    """The one error line (the commands' progress goes to standard error too)."""
    lines = [line for line in err.splitlines() if line.startswith("fibrobot: error: ")]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def _nothing_calibrated(data):
    assert not list(data.rglob("*.json")), "a calibration was made"


def _autograsp(data, *more):
    return main(["autograsp", "--sim", "--mode", "dry-fiber", "--trials", "1", "--data-dir", str(data),
                 "--run-dir", str(data / "runs"), *more])


def test_autograsp_refuses_a_calibration_that_does_not_exist(tmp_path, capsys):
    data = tmp_path / "data"
    assert _autograsp(data, "--calibration", str(tmp_path / "nonexistent")) == 2
    assert "nonexistent: no such file or folder" in _one_line(capsys.readouterr().err)
    _nothing_calibrated(data)


@pytest.mark.parametrize("what", ["folder", "file"])
def test_autograsp_refuses_a_calibration_at_another_zoom(stereo_calibration, tmp_path, capsys, what):
    data = tmp_path / "data"
    store = edited_store(stereo_calibration, tmp_path / "at3x", _at_3x)
    source = store if what == "folder" else next(store.glob("*_N_*.json"))
    assert _autograsp(data, "--calibration", str(source), "--zoom", "2") == 2
    line = _one_line(capsys.readouterr().err)
    assert ("holds zooms 3: choose one with --zoom" in line if what == "folder"
            else "made at 3X; the optics are at 2X" in line)
    _nothing_calibrated(data)
    assert len(list(store.glob("*.json"))) == 3  # nothing added to the store given


def test_autograsp_refuses_a_store_with_the_cameras_exchanged(stereo_calibration, tmp_path, capsys):
    data = tmp_path / "data"
    store = edited_store(stereo_calibration, tmp_path / "swapped", _swapped)
    assert _autograsp(data, "--calibration", str(store)) == 2
    line = _one_line(capsys.readouterr().err)
    assert "camera 1 and camera 2 exchanged" in line and "recalibrate" in line
    assert all(not p.read_text(encoding="utf-8").strip() for p in (data / "runs").rglob("cycles.jsonl"))  # no cycle


def test_stereo_analyze_refuses_a_calibration_that_does_not_exist(tmp_path, capsys):
    assert main(["analyze", "--mode", "dry-fiber", "--calibration", str(tmp_path / "nonexistent"), *PAIR]) == 2
    assert "nonexistent" in _one_line(capsys.readouterr().err)


def test_stereo_analyze_refuses_a_damaged_n_file_never_using_s_frame(stereo_calibration, tmp_path, capsys):
    store = edited_store(stereo_calibration, tmp_path / "store")
    n_file = next(store.glob("*_N_*.json"))
    n_file.write_text(n_file.read_text(encoding="utf-8")[:300], encoding="utf-8")
    out = tmp_path / "r.json"
    assert main(["analyze", "--mode", "dry-fiber", "--calibration", str(store), *PAIR, "--json", str(out)]) == 2
    line = _one_line(capsys.readouterr().err)
    assert n_file.name in line and "corrupt" in line and "move it out of" in line
    assert not out.exists()  # no result in S's frame


def test_stereo_analyze_refuses_another_zoom_and_exchanged_cameras(stereo_calibration, tmp_path, capsys):
    assert main(["analyze", "--mode", "dry-fiber", "--calibration", str(stereo_calibration), "--zoom", "3",
                 *PAIR]) == 2
    assert "at 3X" in _one_line(capsys.readouterr().err)
    at3 = edited_store(stereo_calibration, tmp_path / "at3x", _at_3x)
    assert main(["analyze", "--mode", "dry-fiber", "--calibration", str(next(at3.glob("*_N_*.json"))),
                 "--zoom", "2", *PAIR]) == 2
    assert "made at 3X" in _one_line(capsys.readouterr().err)
    swapped = edited_store(stereo_calibration, tmp_path / "swapped", _swapped)
    assert main(["analyze", "--mode", "dry-fiber", "--calibration", str(swapped), *PAIR]) == 2
    assert "camera 2 east of camera 1" in _one_line(capsys.readouterr().err)


def test_stereo_analyze_refuses_calibrations_made_with_different_cameras(stereo_calibration, tmp_path, capsys):
    def other_camera_for_s(doc):
        if doc["manipulator"] == "S":
            doc["cameras"][1]["serial"] = "50-0536911111"

    store = edited_store(stereo_calibration, tmp_path / "mixed", other_camera_for_s)
    assert main(["analyze", "--mode", "dry-fiber", "--calibration", str(store), *PAIR]) == 2
    line = _one_line(capsys.readouterr().err)
    assert "N and S were made with different cameras" in line and "50-0536911111" in line


def test_a_manipulator_outside_the_set_is_refused_on_the_command_line(stereo_calibration, tmp_path, capsys):
    def escape(doc):
        doc["manipulator"] = "../../../../x"

    store = edited_store(stereo_calibration, tmp_path / "escape", escape)
    one = next(store.glob("*.json"))
    assert main(["analyze", "--mode", "dry-fiber", "--calibration", str(one), *PAIR]) == 2
    assert "'../../../../x' is not one of N, S, W" in _one_line(capsys.readouterr().err)
    data = tmp_path / "data"
    assert _autograsp(data, "--calibration", str(one)) == 2
    assert "'../../../../x' is not one of N, S, W" in _one_line(capsys.readouterr().err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["data", "escape"]  # nothing written beside


def test_rig_check_reports_a_store_with_the_cameras_exchanged(stereo_calibration, tmp_path, capsys):
    store = edited_store(stereo_calibration, tmp_path / "swapped", _swapped)
    assert main(["rig-check", "--sim", "--zoom", "2", "--calibrations", str(store)]) == 0
    out = capsys.readouterr().out
    assert out.count("camera 1 and camera 2 exchanged") == 3
    assert main(["rig-check", "--sim", "--zoom", "2", "--calibrations", str(stereo_calibration)]) == 0
    assert capsys.readouterr().out.count(": usable") == 3


def test_rig_check_refuses_a_calibration_store_that_does_not_exist(tmp_path, capsys):
    """A mistyped --calibrations is not a report of "none" (exit 0), it is bad input."""
    assert main(["rig-check", "--sim", "--calibrations", str(tmp_path / "nonexistent")]) == 2
    assert "--calibrations" in _one_line(capsys.readouterr().err)
    (tmp_path / "file.json").write_text("{}", encoding="utf-8")
    assert main(["rig-check", "--sim", "--calibrations", str(tmp_path / "file.json")]) == 2
    assert "not a folder" in _one_line(capsys.readouterr().err)
