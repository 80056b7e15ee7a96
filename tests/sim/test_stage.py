import numpy as np
import pytest

from fibrobot_core.sim.scene import random_fiber_scene
from fibrobot_core.sim.stage import inverse_stage_transform, scene_on_stage, stage_transform


def test_stage_moves_points_and_back():
    pts = np.array([[1000.0, 0.0, 5.0], [0.0, 0.0, 0.0]])
    moved = stage_transform(pts, angle_deg=90.0, xy_um=(10.0, 20.0), axis_um=(0.0, 0.0))
    assert moved[0] == pytest.approx([10.0, 1020.0, 5.0])
    back = inverse_stage_transform(moved, angle_deg=90.0, xy_um=(10.0, 20.0))
    assert back == pytest.approx(pts)


def test_scene_on_stage_keeps_fiber_lengths():
    scene = random_fiber_scene(3, n_fibers=3, field_um=(2000.0, 2000.0), length_um=(300.0, 600.0))
    turned = scene_on_stage(scene, angle_deg=33.0, xy_um=(5.0, -7.0), axis_um=(1000.0, 1000.0))
    assert [f.length_um for f in turned.fibers] == pytest.approx([f.length_um for f in scene.fibers])
