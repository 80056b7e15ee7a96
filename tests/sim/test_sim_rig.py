"""The simulated rig: both tilted views of a scene with moving grippers."""

from __future__ import annotations

import numpy as np
import pytest

from fibrobot_core.sim.rig import SimulatedRig
from fibrobot_core.vision import analyze_image


@pytest.fixture(scope="module")
def sim():
    from fibrobot_core.sim.scene import random_fiber_scene

    scene = random_fiber_scene(2, n_fibers=8, field_um=(4000.0, 3400.0), length_um=(600.0, 1500.0),
                               width_um=(20.0, 50.0), max_lift_um=150.0, min_gap_um=150.0)
    s = SimulatedRig(scene=scene, seed=2)
    yield s
    s.close()


def test_both_views_show_the_scene_under_the_backlight(sim):
    frames = [cam.grab() for cam in sim.cameras]
    assert all(f.image.shape == (2056, 2452) for f in frames)
    counts = [len(analyze_image(f.image, um_per_px=sim.um_per_px, mode="dry-fiber").objects) for f in frames]
    assert min(counts) >= 6  # of 8 separate fibers; a few may leave the tilted field of view


def test_markers_appear_under_the_calibration_light_and_follow_the_manipulator(sim):
    rig = sim.rig
    rig.backlight.set_intensity_percent(0)
    rig.calibration_light.set_intensity_percent(100)
    cam = sim.cameras[0]
    before = sim.designated_dot_um("N")
    u0, v0 = cam.geometry.project(before[None, :])[0]
    img = cam.grab().image
    assert img[int(round(v0)), int(round(u0))] < 80  # a dark dot on the bright jaw

    for status in rig.manipulators["N"].move_to_um((300.0, 200.0, 0.0)):
        status.wait()
    after = sim.designated_dot_um("N")
    assert np.linalg.norm(after - before) == pytest.approx(np.hypot(300, 200), abs=1e-6)
    u1, v1 = cam.geometry.project(after[None, :])[0]
    img = cam.grab().image
    assert img[int(round(v1)), int(round(u1))] < 80
    assert np.hypot(u1 - u0, v1 - v0) > 100  # it moved across the image
    rig.calibration_light.set_intensity_percent(0)
    rig.backlight.set_intensity_percent(100)
