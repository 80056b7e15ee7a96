"""The same scene in four orientations gives the same choices (issue: repeatability)."""

from __future__ import annotations

import numpy as np
import pytest

from fibrobot_core.analysis import analyze_image
from fibrobot_core.grasp.repeatability import repeatability, rot90_point_back
from fibrobot_core.sim.render import render_top_view
from fibrobot_core.sim.scene import random_fiber_scene

UM = 4.49


@pytest.mark.parametrize("k", range(4))
def test_points_map_back_from_each_rotation(k):
    img = np.zeros((5, 8))
    img[1, 6] = 1
    rotated = np.rot90(img, k)
    v, u = np.argwhere(rotated)[0]
    assert rot90_point_back(np.array([[u, v]]), k, rotated.shape).tolist() == [[6.0, 1.0]]


def test_generated_wet_scene_is_chosen_the_same_in_four_orientations():
    scene = random_fiber_scene(21, n_fibers=8, field_um=(1100 * UM, 900 * UM), length_um=(800.0, 2400.0),
                               width_um=(20.0, 45.0), curl_deg_per_mm=40.0, min_gap_um=150.0)
    image, _ = render_top_view(scene, um_per_px=UM, image_shape=(900, 1100), seed=21)
    choices = []
    for k in range(4):
        rotated = np.ascontiguousarray(np.rot90(image, k))
        result = analyze_image(rotated, um_per_px=UM)
        choices.append([rot90_point_back(o.wet_grasp.grasp_points_px, k, rotated.shape)
                        for o in result.objects if o.wet_grasp.graspable])
    rep = repeatability(choices, um_per_px=UM)
    assert rep.n_chosen_any >= 4
    assert rep.agreement == 1.0
    assert rep.mean_spread_um <= 20.0


def test_repeatability_counts_a_fiber_missing_in_one_orientation():
    pair = np.array([[10.0, 10.0], [100.0, 10.0]])
    other = np.array([[10.0, 200.0], [100.0, 200.0]])
    shifted = pair + [2.0, 0.0]
    rep = repeatability([[pair, other], [shifted, other], [pair], [pair, other]], um_per_px=1.0)
    assert rep.n_chosen_any == 2 and rep.n_chosen_all == 1
    assert rep.agreement == 0.5
    assert rep.spreads_um == [2.0]
