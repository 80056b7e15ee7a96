"""Skeleton analysis and classification (SPEC 3.4) on drawn objects."""

from __future__ import annotations

import numpy as np
import pytest

from fibrobot_core.analysis import analyze_image
from fibrobot_core.vision.params import SkeletonParams
from fibrobot_core.vision.skeleton import describe_skeleton
from fibrobot_core.vision.thinning import pad_binary
from tests.vision.drawing import frame, half_max_width, stroke, to_uint8

UM = 2.0  # µm per pixel in these tests


def only(result, cls=None):
    objs = [o for o in result.objects if cls is None or o.object_class == cls]
    assert len(objs) == 1, [(o.object_class, o.reason) for o in result.objects]
    return objs[0]


def test_straight_fiber_length_width_and_curl():
    img = stroke(frame(), [(40, 100), (260, 100)], 9, 150)
    true_width_px = half_max_width(img, 150)
    obj = only(analyze_image(to_uint8(img), um_per_px=UM))
    assert obj.object_class == "fiber" and obj.reason == ""
    assert obj.length_px == pytest.approx(220, abs=12)
    assert obj.length_um == pytest.approx(obj.length_px * UM)
    assert obj.width_um == pytest.approx(true_width_px * UM, rel=0.1)
    assert obj.curl == pytest.approx(1.0, abs=0.02)
    assert len(obj.end_points_px) == 2 and len(obj.branch_points_px) == 0
    # the path runs end to end, 8-connected, with no repeated pixel
    path = obj.path_px
    assert {tuple(path[0]), tuple(path[-1])} == {tuple(p) for p in obj.end_points_px}
    assert np.abs(np.diff(path, axis=0)).max() == 1
    assert len({tuple(p) for p in path}) == len(path)


def test_diagonal_steps_count_sqrt2():
    img = stroke(frame((300, 300)), [(40, 40), (240, 240)], 7, 150)
    obj = only(analyze_image(to_uint8(img), um_per_px=UM))
    assert obj.length_px == pytest.approx(200 * np.sqrt(2), rel=0.06)


def test_curled_fiber_has_curl_above_one():
    t = np.linspace(0, np.pi, 80)
    pts = np.column_stack([150 + 100 * np.cos(t), 170 - 100 * np.sin(t)])
    obj = only(analyze_image(to_uint8(stroke(frame((220, 300)), pts, 7, 150)), um_per_px=UM))
    assert obj.object_class == "fiber"
    assert obj.curl == pytest.approx(np.pi / 2, rel=0.05)  # half circle: arc / diameter


def test_crossing_is_a_bond_with_four_ends():
    img = frame((300, 300))
    stroke(img, [(40, 60), (260, 240)], 11, 160)
    stroke(img, [(50, 230), (250, 70)], 9, 120)
    obj = only(analyze_image(to_uint8(img), um_per_px=UM))
    assert obj.object_class == "bond", obj.reason
    assert len(obj.end_points_px) == 4 and len(obj.branch_points_px) in (1, 2)
    assert obj.curl is None and len(obj.path_px) == 0


def test_two_crossings_far_apart_are_an_overlap_not_a_bond():
    img = frame((300, 400))
    stroke(img, [(20, 100), (380, 100)], 9, 150)
    stroke(img, [(100, 30), (100, 160), (300, 160), (300, 30)], 9, 150)
    obj = only(analyze_image(to_uint8(img), um_per_px=UM))
    assert obj.object_class == "other"
    assert obj.reason.startswith("overlap: branch points")


def test_loop_is_other_with_reason():
    t = np.linspace(0, 2 * np.pi, 120)
    pts = np.column_stack([150 + 70 * np.cos(t), 110 + 70 * np.sin(t)])
    obj = only(analyze_image(to_uint8(stroke(frame((220, 300)), pts, 7, 150)), um_per_px=UM))
    assert obj.object_class == "other"
    assert obj.reason.startswith("loop")


def test_t_junction_is_other():
    img = frame((300, 300))
    stroke(img, [(30, 150), (270, 150)], 9, 150)
    stroke(img, [(150, 150), (150, 30)], 9, 150)
    obj = only(analyze_image(to_uint8(img), um_per_px=UM))
    assert obj.object_class == "other" and "3 end points" in obj.reason


def test_describe_skeleton_of_hand_drawn_line():
    skel = np.zeros((5, 12), bool)
    skel[2, 1:11] = True
    mask = np.zeros_like(skel)
    mask[1:4, 1:11] = True
    d = describe_skeleton(pad_binary(skel), mask, um_per_px=1.0, params=SkeletonParams())
    assert d.object_class == "fiber"
    assert d.length_px == pytest.approx(9.0)
    assert d.width_px == pytest.approx(3.5, abs=0.6)
    assert sorted(map(tuple, d.end_points_rc.tolist())) == [(2, 1), (2, 10)]
