"""The simulated rig: both tilted views of a scene with moving grippers."""

from __future__ import annotations

import numpy as np
import pytest

from fibrobot_core.analysis import analyze_image
from fibrobot_core.sim.rig import SimulatedRig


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


def grey8(image: np.ndarray) -> np.ndarray:
    """A frame on the 8-bit grey scale (the built-in Fibrobot II's cameras are Mono12)."""
    return image.astype(float) * (255.0 / 4095.0) if image.dtype == np.uint16 else image.astype(float)


def test_markers_appear_under_the_calibration_light_and_follow_the_manipulator(sim):
    rig = sim.rig
    rig.backlight.set_intensity_percent(0)
    rig.calibration_light.set_intensity_percent(100)
    cam = sim.cameras[0]
    before = sim.designated_dot_um("N")
    u0, v0 = cam.geometry.project(before[None, :])[0]
    img = grey8(cam.grab().image)
    assert img[int(round(v0)), int(round(u0))] < 80  # a dark dot on the bright jaw

    z = rig.manipulators["N"].position_um()[2]  # (raised from its mark by the referencing)
    for status in rig.manipulators["N"].move_to_um((300.0, 200.0, z)):
        status.wait()
    after = sim.designated_dot_um("N")
    assert np.linalg.norm(after - before) == pytest.approx(np.hypot(300, 200), abs=1e-6)
    u1, v1 = cam.geometry.project(after[None, :])[0]
    img = grey8(cam.grab().image)
    assert img[int(round(v1)), int(round(u1))] < 80
    assert np.hypot(u1 - u0, v1 - v0) > 100  # it moved across the image
    rig.calibration_light.set_intensity_percent(0)
    rig.backlight.set_intensity_percent(100)


def _straight_fiber_scene(length_um: float = 800.0):
    from fibrobot_core.sim.scene import FiberModel, FiberScene

    x = np.linspace(2000.0 - length_um / 2, 2000.0 + length_um / 2, 201)
    line = np.column_stack([x, np.full_like(x, 1700.0), np.full_like(x, 50.0)])
    return FiberScene((FiberModel(line, 30.0, np.full(len(x), 150.0)),), (4000.0, 3400.0))


def test_fibrobot1_profile_is_one_top_camera_over_wet_fibers():
    from pathlib import Path

    profile = Path(__file__).resolve().parents[2] / "fibrobot_core" / "hardware" / "rigs" / "fibrobot1_sim.toml"
    s = SimulatedRig(profile=profile, zoom=1.0, seed=3)
    try:
        assert [c.name for c in s.cameras] == ["top camera"]
        assert s.profile.gripper.model == "SG-06-EX" and s.profile.gripper.tip_width_um == 100
        axis = s.cameras[0].geometry.R[2]  # the optical axis in the stage frame
        assert np.degrees(np.arccos(-axis[2])) < 2.0  # looking straight down (within its misalignment)
        assert all(np.ptp(f.centerline_um[:, 2]) == 0 for f in s.scene.fibers)  # planar, in the water film
        result = analyze_image(s.cameras[0].grab().image, um_per_px=s.um_per_px, mode="wet")
        assert sum(o.wet_grasp is not None and o.wet_grasp.graspable for o in result.objects) >= 3
    finally:
        s.close()


def test_the_simulated_navitar_powers_up_unhomed_and_the_rig_homes_it_at_opening():
    """Its counts read 0 wherever the motors were: opening the rig homes both ("auto"), so the zoom the
    driver reads is the one the optics truly have; a profile that says never would read a wrong zoom."""
    from dataclasses import replace

    from fibrobot_core.hardware.profile import load_profile

    s = SimulatedRig(scene=_straight_fiber_scene(), zoom=2.0, seed=1)
    try:
        assert [m.homings for m in s.devices.optics.motors.values()] == [1, 1]
        assert s.rig.optics.homed_motors == (1, 2)
        assert s.rig.optics.zoom() == pytest.approx(2.0)
        assert s.um_per_px == pytest.approx(18970 * 0.58 / 2.0 / 2452, rel=1e-3)  # the truth agrees
    finally:
        s.close()
    profile = load_profile()
    never = replace(profile, optics=replace(profile.optics, home="never"))
    s = SimulatedRig(profile=never, scene=_straight_fiber_scene(), zoom=2.0, seed=1)
    try:
        assert s.rig.optics.homed_motors == () and s.rig.optics.zoom() == pytest.approx(2.0)  # it says 2X
        assert s.um_per_px < 0.5 * 18970 * 0.58 / 2.0 / 2452  # and is far beyond (11000 steps further)
    finally:
        s.close()


def test_zoom_through_the_navitar_driver_rescales_the_views():
    s = SimulatedRig(scene=_straight_fiber_scene(), zoom=2.0, seed=1)
    try:
        lengths = []
        for zoom in (2.0, 4.0):
            s.rig.optics.set_zoom(zoom)
            s.clock.sleep(2.0)  # the zoom motor's travel
            assert s.um_per_px == pytest.approx(18970 * 0.58 / zoom / 2452, rel=1e-3)
            objs = analyze_image(s.cameras[0].grab().image, um_per_px=s.um_per_px, mode="dry-fiber").objects
            assert len(objs) == 1
            lengths.append((objs[0].length_px, objs[0].length_um))
        assert lengths[1][0] / lengths[0][0] == pytest.approx(2.0, rel=0.03)  # twice the pixels
        assert lengths[1][1] == pytest.approx(lengths[0][1], rel=0.03)  # the same fiber in µm
    finally:
        s.close()


def test_defocus_blurs_and_a_focus_sweep_finds_the_sample():
    import cv2

    s = SimulatedRig(scene=_straight_fiber_scene(), zoom=3.0, seed=1)
    try:
        optics, focus = s.rig.optics, s.focus

        def sharpness_at(z_um):
            optics.move_focus(focus.steps_for_plane(z_um))
            s.clock.sleep(2.0)
            cam = s.cameras[1]
            u, v = np.round(cam.geometry.project(np.array([[2000.0, 1700.0, 50.0]]))[0]).astype(int)
            crop = cam.grab().image[v - 150:v + 150, u - 150:u + 150].astype(np.float32)
            smooth = cv2.GaussianBlur(crop, (0, 0), 1.0)
            gu, gv = cv2.Sobel(smooth, cv2.CV_32F, 1, 0), cv2.Sobel(smooth, cv2.CV_32F, 0, 1)
            return float(np.mean(gu ** 2 + gv ** 2))  # edge energy: falls as the fiber's edges blur

        planes = np.arange(-400.0, 501.0, 100.0)
        scores = [sharpness_at(z) for z in planes]
        best = planes[int(np.argmax(scores))]
        assert abs(best - 50.0) <= focus.depth_of_field_um(3.0)  # the fibers lie at 50 µm
        assert scores[0] < 0.5 * max(scores) and scores[-1] < 0.5 * max(scores)
        assert s.blur_sigma_px() > 3 * DEFAULT_PSF
    finally:
        s.close()


DEFAULT_PSF = 1.0


def test_a_still_sample_is_rendered_once_and_any_change_renders_it_again(monkeypatch):
    """The live view grabs at 10 Hz: a sample that has not moved is not drawn again (only the sensor
    noise is new), and whatever moves it (the stage, the zoom, a lifted fiber) is seen at once."""
    import dataclasses

    import fibrobot_core.sim.camera as camera_module

    s = SimulatedRig(scene=_straight_fiber_scene(), seed=3)
    try:
        cam = s.cameras[0]
        calls = []
        real = camera_module.draw_fibers
        monkeypatch.setattr(camera_module, "draw_fibers", lambda *a, **k: calls.append(1) or real(*a, **k))
        first, second = grey8(cam.grab().image), grey8(cam.grab().image)
        assert len(calls) == 1 and not np.array_equal(first, second)  # new noise, the same sample
        assert np.abs(first - second).mean() < 3
        s.rig.axes["stage.x"].move_to(200.0).wait()
        moved = grey8(cam.grab().image)
        assert len(calls) == 2
        fiber = s.handling.scene.fibers[0]
        lifted = dataclasses.replace(fiber, centerline_um=fiber.centerline_um + [0.0, 0.0, 300.0])
        s.handling.scene = dataclasses.replace(s.handling.scene, fibers=(lifted,) + s.handling.scene.fibers[1:])
        cam.grab()
        assert len(calls) == 3
        assert np.abs(moved - first).max() > 50  # the stage's move is seen
    finally:
        s.close()


def test_the_fibers_brightness_follows_the_backlights_intensity():
    s = SimulatedRig(scene=_straight_fiber_scene(), seed=4)
    try:
        cam = s.cameras[0]
        full = cam.grab().image.astype(float)
        s.rig.backlight.set_intensity_percent(50.0)
        half = cam.grab().image.astype(float)
        fiber = full > 100  # the fiber's pixels at full light
        assert fiber.sum() > 100
        assert np.median(half[fiber] / full[fiber]) == pytest.approx(0.5, abs=0.08)
    finally:
        s.close()
