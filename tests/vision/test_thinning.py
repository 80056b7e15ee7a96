"""Guo-Hall thinning must be pixel-identical to skimage.morphology.thin."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from skimage.morphology import thin as skimage_thin

from fibrobot_core.errors import BadInputError
from fibrobot_core.vision import thin
from fibrobot_core.vision.frames import as_grey_frame, read_image
from fibrobot_core.vision.neighbourhood import GUO_HALL_LUT_EVEN, GUO_HALL_LUT_ODD
from tests.conftest import REAL_FIBER_IMAGES


def test_lookup_tables_from_spec_formulas_equal_skimage_tables():
    from skimage.morphology._skeletonize import G123_LUT, G123P_LUT

    assert np.array_equal(GUO_HALL_LUT_ODD.astype(bool), G123_LUT)
    assert np.array_equal(GUO_HALL_LUT_EVEN.astype(bool), G123P_LUT)


@settings(max_examples=400, deadline=None)
@given(arrays(np.bool_, st.tuples(st.integers(1, 48), st.integers(1, 48))))
def test_identical_to_skimage_on_random_masks(mask):
    assert np.array_equal(thin(mask), skimage_thin(mask))


@st.composite
def blob_masks(draw):
    """Masks made of thick strokes and discs, like segmented fibers."""
    h = draw(st.integers(8, 96))
    w = draw(st.integers(8, 96))
    img = np.zeros((h, w), np.uint8)
    for _ in range(draw(st.integers(1, 6))):
        p0 = (draw(st.integers(-5, w + 5)), draw(st.integers(-5, h + 5)))
        p1 = (draw(st.integers(-5, w + 5)), draw(st.integers(-5, h + 5)))
        cv2.line(img, p0, p1, 1, draw(st.integers(1, 14)))
        if draw(st.booleans()):
            cv2.circle(img, p1, draw(st.integers(1, 12)), 1, -1)
    return img.astype(bool)


@settings(max_examples=300, deadline=None)
@given(blob_masks())
def test_identical_to_skimage_on_stroke_masks(mask):
    assert np.array_equal(thin(mask), skimage_thin(mask))


@pytest.mark.slow  # full-size real frames, ~16 s in all
@pytest.mark.parametrize("path", REAL_FIBER_IMAGES, ids=lambda p: p.name)
def test_identical_to_skimage_on_real_images(path):
    frame, _ = as_grey_frame(read_image(path))
    for q in (30, 60, 85):
        mask = frame >= np.percentile(frame, q)
        assert np.array_equal(thin(mask), skimage_thin(mask)), f"{path.name} at percentile {q}"


def test_identical_on_generated_frame():
    from fibrobot_core.sim.render import render_top_view
    from fibrobot_core.sim.scene import random_fiber_scene

    scene = random_fiber_scene(3, n_fibers=6, field_um=(1200.0, 900.0), length_um=(300.0, 800.0))
    image, _ = render_top_view(scene, um_per_px=2.0, image_shape=(450, 600), seed=3)
    mask = image >= 30
    assert np.array_equal(thin(mask), skimage_thin(mask))


def test_input_is_not_modified_and_nonzero_counts_as_foreground():
    mask = np.zeros((20, 20), np.uint8)
    mask[5:15, 4:16] = 255
    before = mask.copy()
    out = thin(mask)
    assert np.array_equal(mask, before)
    assert out.dtype == np.bool_ and out.shape == mask.shape
    assert np.array_equal(out, skimage_thin(mask.astype(bool)))


def test_border_pixels_are_thinned_like_skimage():
    mask = np.ones((12, 30), bool)  # touches every border
    assert np.array_equal(thin(mask), skimage_thin(mask))


def test_rejects_non_2d_input():
    with pytest.raises(BadInputError, match="2D"):
        thin(np.zeros((3, 4, 5), bool))


def test_empty_and_full_inputs():
    assert not thin(np.zeros((5, 7), bool)).any()
    assert np.array_equal(thin(np.ones((1, 1), bool)), skimage_thin(np.ones((1, 1), bool)))
    assert thin(np.zeros((0, 0), bool)).shape == (0, 0)
