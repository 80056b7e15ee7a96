"""Segmentation (SPEC 3.1) on drawn frames and generated scenes with ground truth."""

from __future__ import annotations

import numpy as np
import pytest

from fibrobot_core.analysis import VisionParams, analyze_image
from fibrobot_core.sim.quality import segmentation_quality
from fibrobot_core.sim.render import RenderSettings, render_top_view
from fibrobot_core.sim.scene import random_fiber_scene
from fibrobot_core.vision import SegmentationParams
from fibrobot_core.vision.segmentation import fill_small_holes, max_diameter_px
from tests.vision.drawing import frame, stroke, to_uint8

UM = 2.0


def test_each_fiber_gets_its_own_threshold():
    img = frame((200, 400))
    stroke(img, [(20, 60), (380, 60)], 9, 200)  # bright
    stroke(img, [(20, 150), (380, 150)], 9, 60)  # dim
    res = analyze_image(to_uint8(img), um_per_px=UM)
    assert len(res.objects) == 2
    bright, dim = sorted(res.objects, key=lambda o: o.bbox_px[1])
    assert bright.threshold > dim.threshold >= 20
    # both keep their true width despite a 3x brightness difference
    assert bright.width_um == pytest.approx(dim.width_um, rel=0.15)


def test_dim_section_does_not_break_the_fiber():
    img = frame((200, 420))
    pts = [(20 + i * 20, 100) for i in range(20)]
    canvas = frame((200, 420), noise=0.0, background=0)
    for i, (a, b) in enumerate(zip(pts[:-1], pts[1:])):
        stroke(canvas, [a, b], 9, 190 if i < 9 or i > 11 else 55)  # dim middle section
    img = np.maximum(img, canvas)
    obj = [o for o in analyze_image(to_uint8(img), um_per_px=UM).objects]
    assert len(obj) == 1 and obj[0].object_class == "fiber"
    assert obj[0].length_px == pytest.approx(380, abs=15)


def test_global_method_uses_one_threshold():
    img = frame((200, 400))
    stroke(img, [(20, 60), (380, 60)], 9, 200)
    stroke(img, [(20, 150), (380, 150)], 9, 60)
    params = VisionParams(segmentation=SegmentationParams(method="global", global_threshold=30))
    res = analyze_image(to_uint8(img), um_per_px=UM, params=params)
    assert [o.threshold for o in res.objects] == [30.0, 30.0]


def test_debris_below_max_diameter_is_removed():
    img = frame((200, 400))
    stroke(img, [(20, 60), (380, 60)], 9, 150)
    stroke(img, [(100, 150), (160, 150)], 9, 150)  # 60 px long: debris at 100 px
    res = analyze_image(to_uint8(img), um_per_px=UM)
    assert len(res.objects) == 1 and res.objects[0].length_px > 300
    keep_all = VisionParams(segmentation=SegmentationParams(max_debris_diameter_px=0))
    assert len(analyze_image(to_uint8(img), um_per_px=UM, params=keep_all).objects) == 2


def test_object_touching_border_is_kept_and_flagged():
    img = frame((200, 400))
    stroke(img, [(-10, 60), (300, 60)], 9, 150)
    stroke(img, [(50, 150), (350, 150)], 9, 150)
    res = analyze_image(to_uint8(img), um_per_px=UM)
    flags = sorted((o.bbox_px[1], o.touches_border) for o in res.objects)
    assert [f for _, f in flags] == [True, False]


def test_sixteen_bit_frame_gives_the_same_objects():
    scene = random_fiber_scene(5, n_fibers=5, field_um=(1600.0, 1200.0), length_um=(300.0, 900.0))
    img8, _ = render_top_view(scene, um_per_px=UM, image_shape=(600, 800), seed=5)
    img16 = img8.astype(np.uint16) * 257
    r8 = analyze_image(img8, um_per_px=UM)
    r16 = analyze_image(img16, um_per_px=UM)
    assert [o.object_class for o in r8.objects] == [o.object_class for o in r16.objects]
    for a, b in zip(r8.objects, r16.objects):
        # the 16-bit frame is smoothed with finer rounding: at most one step apart
        assert abs(a.threshold - b.threshold) <= SegmentationParams().t_step
        assert a.length_px == pytest.approx(b.length_px, rel=0.02)


def test_twelve_bit_data_in_sixteen_bit_container():
    scene = random_fiber_scene(5, n_fibers=3, field_um=(1600.0, 1200.0), length_um=(300.0, 900.0))
    img8, _ = render_top_view(scene, um_per_px=UM, image_shape=(600, 800), seed=5)
    img12 = (img8.astype(np.uint32) * 4095 // 255).astype(np.uint16)
    params = VisionParams(segmentation=SegmentationParams(sixteen_bit_depth=12))
    r12 = analyze_image(img12, um_per_px=UM, params=params)
    r8 = analyze_image(img8, um_per_px=UM)
    assert len(r12.objects) == len(r8.objects) > 0
    for a, b in zip(r8.objects, r12.objects):
        assert abs(a.threshold - b.threshold) <= SegmentationParams().t_step


def test_generated_scene_quality_meets_targets():
    """Thesis Table III measures, with brightness varying up to 3x along and
    between fibers (the benchmark measures many more scenes)."""
    scene = random_fiber_scene(11, n_fibers=12, field_um=(3000.0, 2400.0), length_um=(400.0, 1200.0))
    image, truth = render_top_view(scene, um_per_px=2.24, image_shape=(1072, 1340), seed=11)
    q = segmentation_quality(truth, analyze_image(image, um_per_px=2.24))
    assert q.detection_ratio >= 0.99
    assert q.breakage_ratio <= 0.02
    assert q.mean_width_error <= 0.10


def test_blurrier_optics_still_segment_every_fiber():
    scene = random_fiber_scene(12, n_fibers=8, field_um=(3000.0, 2400.0), length_um=(400.0, 1200.0))
    settings = RenderSettings(psf_sigma_px=2.0, noise_sigma=3.0)
    image, truth = render_top_view(scene, um_per_px=2.24, image_shape=(1072, 1340), seed=12, settings=settings)
    q = segmentation_quality(truth, analyze_image(image, um_per_px=2.24))
    assert q.detection_ratio == 1.0 and q.breakage_ratio == 0.0


def test_fill_small_holes_keeps_a_loop_open():
    m = np.ones((20, 20), bool)
    m[5, 5] = False
    m[10:12, 10:13] = False
    assert fill_small_holes(m, 1).sum() == 400 - 6
    assert fill_small_holes(m, 6).all()
    ring = np.ones((40, 40), bool)
    ring[5:35, 5:35] = False
    assert np.array_equal(fill_small_holes(ring, 30), ring)


def test_max_diameter_is_the_feret_diameter():
    m = np.zeros((50, 50), bool)
    m[10, 5:45] = True
    assert max_diameter_px(m) == pytest.approx(39.0)
    m2 = np.zeros((50, 50), bool)
    np.fill_diagonal(m2, True)
    assert max_diameter_px(m2) == pytest.approx(49 * np.sqrt(2))
