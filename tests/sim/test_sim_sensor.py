"""The simulated cameras render a real camera: uneven light, vignetting, dust, shot and read noise,
hot and dead pixels, Mono8 / Mono12, and fibers whose brightness follows their angle to the crossed
polarizers (issue 15, Deliver 6)."""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pytest

from fibrobot_core.clock import VirtualClock
from fibrobot_core.hardware.profile import builtin_profile, load_profile, with_ideal_cameras
from fibrobot_core.hardware.profile_specs import SimulatedCameraSpec
from fibrobot_core.sim.camera import SimCamera
from fibrobot_core.sim.scene import FiberModel, FiberScene

SHAPE = (240, 300)  # small frames: the model is per pixel, the size does not matter
UM_PER_PX = 2.0
REAL = SimulatedCameraSpec()


def straight_fiber_scene(angle_deg: float, *, grey: float = 100.0) -> FiberScene:
    """One straight fiber 300 µm long through the field's centre at ``angle_deg`` in the image."""
    centre = np.array([SHAPE[1] * UM_PER_PX / 2, SHAPE[0] * UM_PER_PX / 2])
    a = np.radians(angle_deg)
    s = np.linspace(-150.0, 150.0, 76)
    xy = centre + np.outer(s, [np.cos(a), np.sin(a)])
    fiber = FiberModel(centerline_um=np.column_stack([xy, np.full(len(s), 10.0)]), width_um=20.0,
                       brightness=np.full(len(s), grey))
    return FiberScene(fibers=(fiber,), field_um=(SHAPE[1] * UM_PER_PX, SHAPE[0] * UM_PER_PX))


EMPTY = FiberScene(fibers=(), field_um=(SHAPE[1] * UM_PER_PX, SHAPE[0] * UM_PER_PX))


def camera(scene=EMPTY, sensor=REAL, *, serial="SIM-WEST", seed=0, backlight=True, stage=None):
    return SimCamera("camera 1", scene, clock=VirtualClock(), um_per_px=UM_PER_PX, image_shape=SHAPE,
                     sensor=sensor, serial=serial, seed=seed, backlight=lambda: backlight, stage=stage,
                     axis_um=(SHAPE[1] * UM_PER_PX / 2, SHAPE[0] * UM_PER_PX / 2))


def mean_frame(cam, n=16) -> np.ndarray:
    return np.mean([cam.grab().image.astype(np.float64) for _ in range(n)], axis=0)


def fiber_grey(cam) -> float:
    """The median grey level on the fiber's middle, less the background there."""
    frame = mean_frame(cam, 4)
    h, w = SHAPE
    centre = frame[h // 2 - 3:h // 2 + 4, w // 2 - 3:w // 2 + 4]
    return float(np.median(centre))


def test_the_backlight_is_uneven_and_vignetted():
    bg = mean_frame(camera())
    h, w = SHAPE
    left, right = np.median(bg[h // 3:2 * h // 3, :20]), np.median(bg[h // 3:2 * h // 3, -20:])
    centre = np.median(bg[h // 2 - 10:h // 2 + 10, w // 2 - 10:w // 2 + 10])
    assert right > left + 5, (left, right)  # the backlight's gradient across the frame
    assert 8 < centre < 20, centre  # light leaking through the crossed polarizers: a dark background
    ideal = mean_frame(camera(sensor=None))
    assert abs(np.median(ideal[:, -20:]) - np.median(ideal[:, :20])) < 9  # the ideal camera: 6 .. 14


def test_vignetting_darkens_the_corners_of_a_fiber_of_even_brightness():
    """A horizontal-ish fiber at 45 degrees near a corner is dimmer than the same fiber in the centre:
    the optics' vignetting (to about 70 % in the corners) and the backlight's gradient."""
    spec = replace(REAL, backlight_gradient=0.0, dust_shadows=0, leak_rise=0.0)
    centre = fiber_grey(camera(straight_fiber_scene(45.0), spec)) - spec.black_level_grey
    h, w = SHAPE
    corner_scene = straight_fiber_scene(45.0)
    shift = np.array([-(w / 2 - 30) * UM_PER_PX, -(h / 2 - 30) * UM_PER_PX, 0.0])
    moved = FiberScene(fibers=(replace(corner_scene.fibers[0],
                                       centerline_um=corner_scene.fibers[0].centerline_um + shift),),
                       field_um=corner_scene.field_um)
    frame = mean_frame(camera(moved, spec), 4)
    corner = float(np.median(frame[27:34, 27:34])) - spec.black_level_grey
    assert 0.6 < corner / centre < 0.85, (corner, centre)


def test_fiber_brightness_follows_its_angle_to_the_polarizers():
    """floor + (1 - floor) sin^2 2phi: a fiber along a polarizer axis at a quarter of its 45-degree
    brightness, never vanishing; the ideal camera shows every angle alike."""
    bg = mean_frame(camera())[SHAPE[0] // 2, SHAPE[1] // 2]
    bright = {a: fiber_grey(camera(straight_fiber_scene(a, grey=60.0))) - bg for a in (0.0, 45.0, 90.0, 135.0)}
    assert bright[0.0] / bright[45.0] == pytest.approx(0.25, abs=0.06), bright
    assert bright[90.0] / bright[135.0] == pytest.approx(0.25, abs=0.06), bright
    ideal = {a: fiber_grey(camera(straight_fiber_scene(a, grey=60.0), None)) for a in (0.0, 45.0)}
    assert ideal[0.0] == pytest.approx(ideal[45.0], abs=3), ideal


def test_turning_the_stage_changes_how_bright_a_fiber_is():
    angle = [0.0]
    cam = camera(straight_fiber_scene(0.0, grey=60.0), stage=lambda: (0.0, 0.0, angle[0]))
    along_axis = fiber_grey(cam)
    angle[0] = 45.0  # the stage turns the fiber to 45 degrees from the polarizer
    assert fiber_grey(cam) > 2.0 * along_axis


def test_shot_and_read_noise():
    """The temporal noise on the background is the read noise with the leak's shot noise; on a
    bright fiber, the shot noise grows with the light (sqrt of the electrons)."""
    spec = replace(REAL, hot_pixel_fraction=0.0, dead_pixel_fraction=0.0)
    cam = camera(straight_fiber_scene(45.0, grey=100.0), spec)
    frames = np.array([cam.grab().image.astype(np.float64) for _ in range(4)])
    h, w = SHAPE
    assert not np.array_equal(frames[0], frames[1])  # noise differs frame to frame
    diff = frames[1] - frames[0]  # the fixed pattern cancels: the temporal noise, times sqrt(2)
    background = diff[10:40, 10:60].std() / np.sqrt(2)
    mean_bg = frames[:, 10:40, 10:60].mean() - spec.black_level_grey
    expected_bg = np.sqrt(spec.read_noise_grey ** 2 + mean_bg * 255 / spec.full_well_e)
    assert background == pytest.approx(expected_bg, rel=0.2)
    on_fiber = frames.mean(axis=0) > 100
    fiber = diff[on_fiber].std() / np.sqrt(2)
    mean_fiber = frames[:, on_fiber].mean() - spec.black_level_grey
    assert fiber == pytest.approx(np.sqrt(spec.read_noise_grey ** 2 + mean_fiber * 255 / spec.full_well_e), rel=0.2)
    assert fiber > 1.3 * background


def test_hot_and_dead_pixels_are_the_cameras_own():
    """Hot pixels show in the dark (backlight off) at the spec's share; the pattern follows the
    camera's serial number, the same at every opening, another camera's another."""
    spec = replace(REAL, hot_pixel_fraction=2e-3, dead_pixel_fraction=1e-3)
    dark = mean_frame(camera(sensor=spec, backlight=False), 8)
    hot = dark > 15
    assert hot.sum() == pytest.approx(2e-3 * dark.size, rel=0.3)
    again = mean_frame(camera(sensor=spec, backlight=False, seed=7), 8) > 15
    # the same camera opened again (other noise): the same defects
    assert (hot & again).sum() >= 0.9 * (hot | again).sum()
    other = mean_frame(camera(sensor=spec, backlight=False, serial="SIM-EAST"), 8) > 15
    assert (hot & other).sum() < 0.2 * hot.sum()
    lit = mean_frame(camera(straight_fiber_scene(45.0), spec), 8)
    dead = lit < spec.black_level_grey + 2  # no response to light: the black level and read noise only
    assert dead.sum() == pytest.approx(1e-3 * lit.size, rel=0.3)
    assert (camera(sensor=None, backlight=False).grab().image > 25).sum() == 0


def test_dust_shadows_darken_the_light_softly():
    clean = replace(REAL, hot_pixel_fraction=0.0, dead_pixel_fraction=0.0)
    with_dust = mean_frame(camera(sensor=replace(clean, dust_shadows=3)), 32)
    without = mean_frame(camera(sensor=replace(clean, dust_shadows=0)), 32)
    ratio = cv2.blur((with_dust - REAL.black_level_grey) / (without - REAL.black_level_grey), (9, 9))
    assert ratio.min() < 0.85  # a shadow 15 % deep or more
    assert 0.2 < np.mean(ratio > 0.97) < 0.99  # the rest of the frame untouched


def test_mono12_is_12_bit_data_in_a_uint16_frame():
    spec8 = replace(REAL, hot_pixel_fraction=0.0, dead_pixel_fraction=0.0)
    spec12 = replace(spec8, pixel_format="Mono12")
    cam12 = camera(straight_fiber_scene(45.0, grey=200.0), spec12)
    frame = cam12.grab().image
    assert frame.dtype == np.uint16 and frame.max() <= 4095 and cam12.pixel_format == "Mono12"
    assert cam12.significant_bits == 12
    ratio = mean_frame(cam12, 4).mean() / mean_frame(camera(straight_fiber_scene(45.0, grey=200.0), spec8), 4).mean()
    assert ratio == pytest.approx(4095 / 255, rel=0.03)
    saturated = camera(straight_fiber_scene(45.0, grey=250.0), spec12)
    saturated.set_exposure_us(100_000.0)
    assert saturated.grab().image.max() == 4095  # full scale is 4095, not 65535


def test_the_exposure_scales_the_light_and_the_hot_pixels():
    spec = replace(REAL, hot_pixel_fraction=2e-3)
    cam = camera(sensor=spec, backlight=False)
    short = cam.grab().image.astype(float)
    cam.set_exposure_us(40_000.0)
    long = cam.grab().image.astype(float)
    hot = short > 30
    assert np.median(long[hot] - spec.black_level_grey) > 1.6 * np.median(short[hot] - spec.black_level_grey)


def test_the_built_in_profiles_use_the_realistic_cameras_and_tests_can_ask_for_the_ideal_one():
    for mode in ("wet", "dry-fiber"):
        profile = load_profile(builtin_profile(mode))
        for spec in (c.simulated for c in profile.cameras):
            assert not spec.ideal and spec.hot_pixel_fraction > 0 and spec.vignetting_corner < 1
        assert all(c.simulated.ideal for c in with_ideal_cameras(profile).cameras)
