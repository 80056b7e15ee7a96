"""Paths: files and folders named by bytes that are not UTF-8 are written and reported (never a
segfault or a UnicodeEncodeError), a field of an input file never chooses where a file goes,
and every result file is written atomically through one helper."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

from fibrobot_core.automation.record import MeasurementRecord
from fibrobot_core.automation.run_folder import RunFolder
from fibrobot_core.calibration.store import CalibrationStore
from fibrobot_core.errors import BadInputError
from fibrobot_core.files import json_text, safe_file_part, write_bytes_atomically, write_text_atomically
from tests.conftest import ROOT, SAMPLE_IMAGE

CAFE = os.fsdecode(b"caf\xe9")  # a Latin-1 name: not UTF-8, so a str with a surrogate escape

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX file names are bytes")


def fibrobot(*args, cwd):
    """The command in a process of its own (a crash in OpenCV must not take the tests with it), with a
    standard output that is strict UTF-8, as on a terminal."""
    env = {**os.environ, "PYTHONIOENCODING": "utf-8:strict", "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "fibrobot_core.cli", *args], cwd=cwd, env=env,
                          capture_output=True, timeout=300)


def test_analyze_writes_overlays_and_json_in_a_folder_not_named_in_utf8(tmp_path):
    folder = tmp_path / CAFE
    folder.mkdir()
    image = folder / "im.png"
    image.write_bytes(SAMPLE_IMAGE.read_bytes())
    proc = fibrobot("analyze", str(image), "--um-per-px", "4.49", "--overlay-dir", str(folder / "ov"),
                    "--json", str(folder / "out.json"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr.decode(errors="replace")
    assert os.listdir(os.fsencode(folder / "ov")) == [b"im_overlay.png"]
    raw = (folder / "out.json").read_bytes()
    raw.decode("utf-8")  # valid UTF-8: the undecodable byte is escaped, \udce9
    assert b"\\udce9" in raw
    doc = json.loads(raw)
    entry = doc["images"][0]
    assert os.fsencode(entry["path"]) == os.fsencode(image)  # the name comes back as the OS's bytes
    assert os.fsencode(entry["overlay"]) == os.fsencode(folder / "ov" / "im_overlay.png")
    assert entry["error"] is None and entry["objects"]


def test_analyze_to_standard_output_with_such_a_name(tmp_path):
    image = tmp_path / f"{CAFE}.png"
    image.write_bytes(SAMPLE_IMAGE.read_bytes())
    proc = fibrobot("analyze", str(image), "--um-per-px", "4.49", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr.decode(errors="replace")
    assert os.fsencode(json.loads(proc.stdout)["images"][0]["path"]) == os.fsencode(image)


def test_sim_scene_writes_its_views_into_such_a_folder(tmp_path):
    out = tmp_path / CAFE / "scene"
    proc = fibrobot("sim-scene", "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr.decode(errors="replace")
    assert sorted(os.listdir(os.fsencode(out))) == [b"truth.json", b"view1.png", b"view2.png"]
    assert b"truth.json in " in proc.stdout and b"\\udce9" in proc.stdout  # printed escaped, not a crash


def test_a_run_folder_under_such_a_folder(tmp_path):
    import numpy as np

    base = tmp_path / CAFE
    run = RunFolder(base, "wet")
    run.event({"event": "note", "where": str(base)})
    run.cycle_recorder()
    run.frames("detect", [np.zeros((16, 16), np.uint8)], {"zoom": 2.0})
    run.close()
    assert os.fsencode(run.folder).startswith(os.fsencode(base))
    frames = os.listdir(os.fsencode(run.folder / "frames"))
    assert frames == [b"c0001_01_detect_camera-1.tiff"]
    events = [json.loads(line) for line in (run.folder / "events.jsonl").read_text(encoding="utf-8").splitlines()]
    assert os.fsencode(events[0]["where"]) == os.fsencode(base)
    record = MeasurementRecord(base / "record.sqlite", read_only=True)
    assert record.db.execute("SELECT folder FROM runs").fetchone()[0] == str(run.folder).replace("\udce9", "\\xe9")
    record.close()


def test_json_text_escapes_what_is_not_utf8_and_gives_the_bytes_back():
    text = json_text({"path": CAFE, "name": "Zoë µm"})
    assert "Zoë µm" in text  # readable text stays as it is
    text.encode("utf-8")  # never a UnicodeEncodeError
    assert os.fsencode(json.loads(text)["path"]) == b"caf\xe9"


BAD_NAMES = ["../../../../x", "/tmp/evil", "a/b", "..", ".", "", "N\x00", "-rf", "x" * 33, 5, None]


class _Cal:
    def __init__(self, name):
        self.document = {"manipulator": name}


@pytest.mark.parametrize("name", BAD_NAMES, ids=repr)
def test_a_calibration_never_names_a_file_outside_the_run_folder(name, tmp_path):
    base = tmp_path / "runs"
    run = RunFolder(base, "wet")
    profile = SimpleNamespace(name="rig", source="built-in")
    before = sorted(p for p in tmp_path.rglob("*"))
    with pytest.raises(BadInputError, match="cannot name a file"):
        run.write_setup(profile=profile, calibrations={name: _Cal(name)}, params={}, mode="wet")
    run.close()
    after = sorted(p for p in tmp_path.rglob("*"))
    created = set(after) - set(before)
    assert all(base in p.parents for p in created), created  # nothing outside the run folders
    assert not list((run.folder / "calibrations").glob("*"))


@pytest.mark.parametrize("name", BAD_NAMES, ids=repr)
def test_the_store_never_names_a_file_by_an_unchecked_manipulator(name, tmp_path):
    store = CalibrationStore(tmp_path / "store")
    with pytest.raises(BadInputError, match="cannot name a file|is not one of N, S, W"):
        store.save({"created": "2026-01-01T00:00:00+00:00", "manipulator": name, "zoom": 2.0})
    assert sorted(p.name for p in tmp_path.rglob("*")) == []


@pytest.mark.parametrize("name", ["N", "S", "W", "N2", "left_arm", "arm-3"])
def test_names_that_can_name_a_file_are_accepted(name):
    assert safe_file_part(name, "manipulator") == name


@pytest.mark.parametrize("name", ["N", "S", "W"])
def test_the_store_names_its_files_by_the_manipulators_it_knows(name, tmp_path):
    store = CalibrationStore(tmp_path)
    path = store.save({"created": "2026-01-01T00:00:00+00:00", "manipulator": name, "zoom": 2.0})
    assert path.parent == tmp_path and f"_{name}_2x" in path.name


def test_the_atomic_writer_leaves_the_old_file_whole_when_the_write_fails(tmp_path, monkeypatch):
    path = write_text_atomically(tmp_path / "report.json", "old")

    def full_disk(*_args):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", full_disk)
    with pytest.raises(OSError, match="No space left"):
        write_bytes_atomically(path, b"new")
    assert path.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["report.json"]


def test_the_atomic_writer_refuses_a_folder(tmp_path):
    with pytest.raises(IsADirectoryError):
        write_bytes_atomically(tmp_path, b"x")


def test_every_result_writer_goes_through_the_one_helper():
    """No module writes a result file by itself: no ``open(..., "w")``, ``write_text``,
    ``write_bytes``, ``cv2.imwrite``, ``tifffile.imwrite`` to a path, or a Qt ``.save(path)``,
    outside fibrobot_core/files.py (the append-only logs of a run folder excepted)."""
    import re

    allowed = {Path("fibrobot_core/files.py")}
    pattern = re.compile(r"cv2\.imwrite\(|\.write_text\(|\.write_bytes\(|open\([^)]*[\"'][wx]b?[\"']"
                         r"|tifffile\.imwrite\((?!encoded)|\.save\(path\)")
    offenders = []
    for package in ("fibrobot_core", "fibrobot_gui"):
        for path in sorted((ROOT / package).rglob("*.py")):
            rel = path.relative_to(ROOT)
            if rel in allowed:
                continue
            for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
                if pattern.search(line) and not line.lstrip().startswith("#"):
                    offenders.append(f"{rel}:{number}: {line.strip()}")
    assert offenders == []
