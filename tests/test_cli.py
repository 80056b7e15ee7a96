"""The fibrobot analyze command: JSON schema, overlays, exit codes."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from fibrobot_core.cli import main
from tests.conftest import REAL_FIBER_IMAGES, SAMPLE_IMAGE

OBJECT_KEYS = {
    "id", "class", "reason", "bbox_px", "end_points_px", "branch_points_px", "path_px",
    "length_px", "length_um", "width_um", "curl", "threshold", "touches_border", "length_steps_um", "tips_px",
}


def run(args, capsys):
    code = main(args)
    out = capsys.readouterr()
    return code, out.out, out.err


def test_sample_image_json_and_overlay(tmp_path, capsys):
    out = tmp_path / "r.json"
    code, _, err = run(
        [ "analyze", str(SAMPLE_IMAGE), "--um-per-px", "4.49", "--json", str(out), "--overlay-dir", str(tmp_path)],
        capsys,
    )
    assert code == 0, err
    doc = json.loads(out.read_text())
    assert doc["schema_version"] == 1
    (image,) = doc["images"]
    assert image["error"] is None and image["um_per_px"] == 4.49
    objs = image["objects"]
    assert all(OBJECT_KEYS <= set(o) for o in objs)
    classes = sorted(o["class"] for o in objs)
    assert classes.count("fiber") == 9 and classes.count("bond") == 1
    for o in objs:
        u0, v0, u1, v1 = o["bbox_px"]
        for u, v in o["end_points_px"] + o["path_px"]:
            assert u0 <= u <= u1 and v0 <= v <= v1
        if o["class"] == "fiber":
            assert len(o["end_points_px"]) == 2 and o["curl"] >= 1.0
            assert o["length_um"] == pytest.approx(o["length_px"] * 4.49, rel=1e-3)
    overlay = np.asarray(Image.open(tmp_path / "sample_fibers_overlay.png"))
    assert overlay.shape == (1028, 1228, 3)


@pytest.mark.parametrize("path", REAL_FIBER_IMAGES, ids=lambda p: p.name)
def test_real_images_analyse_without_error(path, tmp_path, capsys):
    out = tmp_path / "r.json"
    code, _, err = run(["analyze", str(path), "--um-per-px", "1.0", "--json", str(out),
                        "--overlay-dir", str(tmp_path)], capsys)
    assert code == 0, err
    image = json.loads(out.read_text())["images"][0]
    assert image["error"] is None
    for o in image["objects"]:
        assert OBJECT_KEYS <= set(o)
    assert (tmp_path / f"{path.stem}_overlay.png").exists()


def test_batch_with_bad_files_still_analyses_the_good_ones(tmp_path, capsys):
    empty = tmp_path / "empty.png"
    empty.write_bytes(b"")
    black = tmp_path / "black.png"
    Image.fromarray(np.zeros((64, 64), np.uint8)).save(black)
    out = tmp_path / "r.json"
    code, _, err = run(["analyze", str(empty), str(SAMPLE_IMAGE), str(tmp_path / "missing.tif"), str(black),
                        "--um-per-px", "4.49", "--json", str(out)], capsys)
    assert code == 2
    images = json.loads(out.read_text())["images"]
    assert [i["error"] is None for i in images] == [False, True, False, False]
    assert "file is empty" in images[0]["error"]
    assert "no such file" in images[2]["error"]
    assert "all black" in images[3]["error"]
    assert len(images[1]["objects"]) == 10
    assert err.count("fibrobot: error:") == 3


def test_bad_parameter_file_exits_2_with_message(tmp_path, capsys):
    p = tmp_path / "p.toml"
    p.write_text("[segmentation]\nt_low = -4\n")
    code, _, err = run(["analyze", str(SAMPLE_IMAGE), "--um-per-px", "4.49", "--params", str(p)], capsys)
    assert code == 2 and "t_low = -4 is out of range" in err


def test_parameter_file_changes_the_analysis(tmp_path, capsys):
    p = tmp_path / "p.toml"
    p.write_text("[segmentation]\nmethod = 'global'\nglobal_threshold = 40\n")
    code, out, _ = run(["analyze", str(SAMPLE_IMAGE), "--um-per-px", "4.49", "--params", str(p)], capsys)
    assert code == 0
    objs = json.loads(out)["images"][0]["objects"]
    assert {o["threshold"] for o in objs} == {40.0}


def test_colour_image_warns(tmp_path, capsys):
    rgb = np.asarray(Image.open(SAMPLE_IMAGE).convert("RGB")).copy()
    rgb[..., 0] //= 2
    path = tmp_path / "colour.png"
    Image.fromarray(rgb).save(path)
    code, out, err = run(["analyze", str(path), "--um-per-px", "4.49"], capsys)
    assert code == 0 and "converted to luminance" in err
    assert json.loads(out)["images"][0]["warnings"]


def test_process_exit_code_and_no_traceback(tmp_path):
    bad = tmp_path / "bad.tif"
    bad.write_bytes(b"II*\x00garbage")
    proc = subprocess.run(
        [sys.executable, "-m", "fibrobot_core.cli", "analyze", str(bad), "--um-per-px", "2"],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.startswith("fibrobot: error:") and "bad.tif" in proc.stderr
    assert json.loads(proc.stdout)["images"][0]["error"]


def test_bad_pixel_size_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["analyze", str(SAMPLE_IMAGE), "--um-per-px", "-3"])
    assert exc.value.code == 2
    assert "must be a positive number" in capsys.readouterr().err


def test_json_path_that_is_a_folder_keeps_the_results_on_stdout(tmp_path, capsys):
    code, out, err = run(["analyze", str(SAMPLE_IMAGE), "--um-per-px", "4.49", "--json", str(tmp_path)], capsys)
    assert code == 2 and "is a folder" in err
    assert json.loads(out)["images"][0]["objects"]
    assert not list(tmp_path.glob("*.tmp"))


def test_a_report_file_that_fails_to_write_at_the_end_keeps_the_results_on_stdout(tmp_path, capsys,
                                                                                   monkeypatch):
    """A disk that fills during a long run: the results are not lost, and the exit says so."""
    import fibrobot_core.cli.common as common

    def full_disk(path, text):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(common, "write_text_atomically", full_disk)
    out_file = tmp_path / "report.json"
    code, out, err = run(["analyze", str(SAMPLE_IMAGE), "--um-per-px", "4.49", "--json", str(out_file)], capsys)
    assert code == 2 and f"cannot write {out_file}: No space left on device" in err
    assert json.loads(out)["images"][0]["objects"] and not out_file.exists()


def test_overlays_of_images_with_the_same_stem_do_not_overwrite(tmp_path, capsys):
    other = tmp_path / "sample_fibers.tif"
    import tifffile

    tifffile.imwrite(other, np.asarray(Image.open(SAMPLE_IMAGE)))
    code, out, _ = run(["analyze", str(SAMPLE_IMAGE), str(other), "--um-per-px", "4.49",
                        "--overlay-dir", str(tmp_path / "ov")], capsys)
    assert code == 0
    overlays = [i["overlay"] for i in json.loads(out)["images"]]
    assert len(set(overlays)) == 2 and all((tmp_path / "ov" / p.split("/")[-1]).exists() for p in overlays)


def test_an_internal_error_costs_only_its_image(tmp_path, capsys, monkeypatch):
    import fibrobot_core.cli.batch as command  # where `fibrobot analyze` analyses each image

    real = command.analyze_image
    calls = []

    def flaky(frame, **kw):
        calls.append(1)
        if len(calls) == 1:
            raise RuntimeError("simulated bug")
        return real(frame, **kw)

    monkeypatch.setattr(command, "analyze_image", flaky)
    code, out, err = run(["analyze", str(SAMPLE_IMAGE), str(SAMPLE_IMAGE), "--um-per-px", "4.49"], capsys)
    images = json.loads(out)["images"]
    assert code == 2 and "internal error (RuntimeError: simulated bug)" in images[0]["error"]
    assert images[1]["error"] is None and images[1]["objects"]
    assert "Traceback" not in err


def test_the_headless_command_takes_its_options_before_the_command_too(capsys, tmp_path):
    image = str(SAMPLE_IMAGE)
    code, out, err = run(["--um-per-px", "4.49", "analyze", image], capsys)
    assert code == 0, err
    assert json.loads(out)["images"][0]["error"] is None
    code, _, err = run(["--tolerance-um", "5", "params"], capsys)
    assert code == 2 and err.startswith("fibrobot: error: params does not take --tolerance-um 5")
    code, out, _ = run([], capsys)
    assert code == 0 and "rig-check" in out and "sim-serve" in out
