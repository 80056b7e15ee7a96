"""Sensor defects (issue 15): hot and dead pixels found and repaired before
the analysis; specks too small to be a particle are not obstacles."""

from __future__ import annotations

import numpy as np

from fibrobot_core.analysis import VisionParams, analyze_image
from fibrobot_core.params import params_from_mapping
from fibrobot_core.vision.defects import isolated_outliers, repair_defects
from fibrobot_core.vision.illumination import FlatField
from tests.vision.drawing import frame, stroke, to_uint8

UM_PER_PX = 2.24


def _fiber_frame(seed=0):
    img = frame((420, 900), background=10, seed=seed, noise=2.5)
    return stroke(img, [(100, 200), (800, 215)], 13, 120)


def test_isolated_hot_and_dead_pixels_are_found_and_only_they_are_repaired():
    img = _fiber_frame()
    clean = to_uint8(img)
    hot = [(50, 60), (0, 5), (208, 400)]  # background, frame border, on the fiber
    dead = [(205, 300)]  # on the fiber
    raw = clean.copy()
    for r, c in hot:
        raw[r, c] = 250
    for r, c in dead:
        raw[r, c] = 0
    found = {tuple(p) for p in isolated_outliers(raw, 25).tolist()}
    assert found == set(hot + dead)
    repaired, n = repair_defects(raw, 25)
    assert n == 4
    changed = np.argwhere(repaired != raw)
    assert {tuple(p) for p in changed.tolist()} <= set(hot + dead)
    for r, c in hot + dead:
        assert abs(int(repaired[r, c]) - int(clean[r, c])) <= 12


def test_the_flat_fields_defect_map_holds_the_dark_frames_hot_and_the_backlights_dead_pixels():
    rng = np.random.default_rng(3)
    dark = np.clip(rng.normal(5, 1, (120, 160)), 0, 255).astype(np.uint8)
    backlight = np.clip(dark + 40 + rng.normal(0, 1, dark.shape), 0, 255).astype(np.uint8)
    dark[10, 20] = backlight[10, 20] = 230  # hot: bright with the light off, and on
    backlight[70, 90] = 2  # dead: dark although lit
    flat = FlatField(dark=dark, backlight=backlight)
    assert {tuple(p) for p in np.argwhere(flat.defect_map()).tolist()} == {(10, 20), (70, 90)}


def _speck_test(speck_side_px: int):
    img = to_uint8(_fiber_frame())
    first = analyze_image(img, um_per_px=UM_PER_PX)
    (fiber,) = first.objects
    assert fiber.wet_grasp.graspable
    u, v = np.rint(fiber.wet_grasp.grasp_points_px[0]).astype(int)
    speck = img.copy()
    speck[v + 35:v + 35 + speck_side_px, u:u + speck_side_px] = 200  # 78 µm from the grasp point
    return analyze_image(speck, um_per_px=UM_PER_PX), (u, v + 35)


def test_a_cluster_of_hot_pixels_is_noise_not_debris_for_the_clearance_rule():
    result, _ = _speck_test(2)  # 2 x 2 hot pixels: not isolated single pixels, smaller than any real particle
    assert result.debris == []
    assert result.objects[0].wet_grasp.graspable


def test_a_real_particle_beside_the_grasp_point_still_blocks_it():
    result, (u, v) = _speck_test(12)  # 27 µm: debris the jaws must respect
    assert len(result.debris) == 1
    decision = result.objects[0].wet_grasp
    clearance_px = VisionParams().grasp_wet.jaw_clearance_um / UM_PER_PX
    if decision.graspable:  # only with grasp points moved away from the particle
        assert np.hypot(*(decision.grasp_points_px - [u, v]).T).min() > clearance_px


def test_defect_repair_can_be_switched_off():
    raw = to_uint8(_fiber_frame())
    raw[50, 60] = 250
    off = params_from_mapping(VisionParams, {"illumination": {"defect_delta": 0}})
    assert analyze_image(raw, um_per_px=UM_PER_PX, params=off).defect_pixels == 0
    assert analyze_image(raw, um_per_px=UM_PER_PX).defect_pixels == 1
