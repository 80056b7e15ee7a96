"""Frames that are not backlit fibers say so (issue 15)."""

from __future__ import annotations

import json

import cv2
import numpy as np
from PIL import Image

from fibrobot_core.analysis import analyze_image
from fibrobot_core.cli import main
from fibrobot_core.sim.imaging_conditions import CONDITIONS, condition_frame
from fibrobot_core.sim.render import draw_fibers
from fibrobot_core.sim.scene import random_fiber_scene
from fibrobot_core.vision.frame_warnings import CODES, FrameWarning, code_of
from fibrobot_core.vision.frames import as_grey_frame

UM_PER_PX = 4.49
NOT_BACKLIT = {"background-not-dark", "inverted", "not-sparse"}


def _fiber_frame(condition="clean", seed=3):
    h, w = 500, 640
    scene = random_fiber_scene(seed, n_fibers=8, field_um=(w * UM_PER_PX, h * UM_PER_PX),
                               length_um=(600.0, 1800.0))
    radiance, _ = draw_fibers(scene, um_per_px=UM_PER_PX, image_shape=(h, w))
    return condition_frame(radiance, condition, seed)


def _photograph(brightest=255.0, seed=0):
    """A textured colour scene: smooth patches of colour up to ``brightest`` with fine texture."""
    rng = np.random.default_rng(seed)
    coarse = rng.uniform(0, brightest, (12, 16, 3)).astype(np.float32)
    smooth = cv2.resize(coarse, (640, 480), interpolation=cv2.INTER_CUBIC)
    texture = cv2.GaussianBlur(rng.normal(0, 150, (480, 640)).astype(np.float32), (0, 0), 1.5)
    return np.clip(smooth + texture[..., None], 0, 255).astype(np.uint8)


def _codes(result):
    return {code_of(w) for w in result.warnings}


def test_an_inverted_frame_says_its_background_is_bright_and_it_looks_inverted():
    result = analyze_image(255 - _fiber_frame(), um_per_px=UM_PER_PX)
    assert {"background-not-dark", "inverted"} <= _codes(result)
    assert any("inverted" in w and "median grey" not in w for w in result.warnings)


def test_a_colour_photograph_says_it_is_not_fibers_on_a_backlight():
    frame, warnings = as_grey_frame(_photograph())
    assert [code_of(w) for w in warnings] == ["colour-converted"]
    assert "background-not-dark" in _codes(analyze_image(frame, um_per_px=UM_PER_PX))
    dim, _ = as_grey_frame(_photograph(brightest=60.0))  # a dark photograph: its texture gives it away
    assert np.median(dim) < 60
    assert _codes(analyze_image(dim, um_per_px=UM_PER_PX)) == {"not-sparse"}


def test_backlit_fiber_frames_under_every_imaging_condition_raise_none_of_these():
    for condition in CONDITIONS:
        result = analyze_image(_fiber_frame(condition), um_per_px=UM_PER_PX)
        assert not (_codes(result) & NOT_BACKLIT), (condition, result.warnings)


def test_warnings_are_strings_with_a_stable_documented_code():
    w = FrameWarning("inverted", "x: inverted")
    assert w == "x: inverted" and w.code == "inverted" and code_of("plain") == "other"
    import pickle

    assert pickle.loads(pickle.dumps(w)).code == "inverted"
    from tests.conftest import ROOT

    doc = (ROOT / "docs" / "vision.md").read_text(encoding="utf-8")
    for code in CODES:
        assert f"`{code}`" in doc, code


def test_the_cli_prints_the_warning_and_lists_its_code(tmp_path, capsys):
    path = tmp_path / "negative.png"
    Image.fromarray(255 - _fiber_frame()).save(path)
    code = main(["analyze", str(path), "--um-per-px", str(UM_PER_PX)])
    out = capsys.readouterr()
    assert code == 0
    (image,) = json.loads(out.out)["images"]
    assert "inverted" in image["warning_codes"]
    assert len(image["warning_codes"]) == len(image["warnings"])
    assert "negative.png: dark objects on a bright background" in out.err
