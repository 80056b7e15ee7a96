import numpy as np
import pytest

from fibrobot_core.sim.optics import fibrobot2_cameras, looking_down


def test_top_camera_maps_the_look_at_point_to_the_image_centre_at_the_pixel_size():
    cam = looking_down(um_per_px=2.0, image_shape=(201, 301), look_at_um=(100.0, 50.0, 0.0))
    uv = cam.project(np.array([[100.0, 50.0, 0.0], [120.0, 50.0, 0.0], [100.0, 60.0, 0.0]]))
    assert uv[0] == pytest.approx([150.0, 100.0])
    assert uv[1] - uv[0] == pytest.approx([10.0, 0.0], abs=1e-3)  # x east = u right
    assert uv[2] - uv[0] == pytest.approx([0.0, 5.0], abs=1e-3)  # y south = v down


def test_tilted_views_see_height_as_opposite_shifts_along_rows():
    """SPEC 8: at 2 µm/px a point 10 µm higher moves about 1.3 px in each view,
    in opposite directions (sin 15 deg x 10 µm / 2 µm per px)."""
    west, east = fibrobot2_cameras(um_per_px=2.0, seed=None)
    low, high = np.array([[0.0, 0.0, 0.0]]), np.array([[0.0, 0.0, 10.0]])
    dw = west.project(high) - west.project(low)
    de = east.project(high) - east.project(low)
    assert abs(dw[0, 0]) == pytest.approx(10 * np.sin(np.radians(15)) / 2, rel=0.02)
    assert dw[0, 0] == pytest.approx(-de[0, 0], rel=1e-6)
    assert abs(dw[0, 1]) < 1e-6  # along rows: epipolar lines run along image rows
    # the matrix form agrees with the projection
    P = west.P
    h = P @ np.array([0.0, 0.0, 10.0, 1.0])
    assert h[:2] / h[2] == pytest.approx(west.project(high)[0])


def test_misaligned_cameras_differ_from_nominal_but_stay_near_affine():
    nominal, _ = fibrobot2_cameras(um_per_px=2.0, seed=None)
    real, _ = fibrobot2_cameras(um_per_px=2.0, seed=3)
    pts = np.array([[1000.0, -800.0, 50.0]])
    shift = np.hypot(*(real.project(pts) - nominal.project(pts))[0])
    assert 0.5 < shift < 400.0
    P = real.P / real.P[2, 3]
    assert np.abs(P[2, :3]).max() < 2e-5  # last row ~ [0 0 0 1], as the thesis's matrix


def test_a_distorting_lens_moves_the_corners_along_the_radius_and_not_the_centre():
    from dataclasses import replace

    cam = looking_down(um_per_px=2.0, image_shape=(2056, 2452), look_at_um=(2000.0, 1700.0, 0.0))
    lens = replace(cam, distortion_px=5.0)
    centre = np.array([cam.K[0, 2], cam.K[1, 2]])
    ideal_corner = np.array([0.0, 0.0])  # the top-left pixel (the farthest corner from the centre: all alike)
    on_glass = np.linalg.solve(cam.P[:, [0, 1, 3]], np.append(ideal_corner, 1.0))
    point = np.array([[on_glass[0] / on_glass[2], on_glass[1] / on_glass[2], 0.0]])
    assert np.allclose(cam.project(point)[0], ideal_corner, atol=1e-6)
    moved = lens.project(point)[0] - ideal_corner
    radial = (ideal_corner - centre) / np.linalg.norm(ideal_corner - centre)
    assert np.linalg.norm(moved) == pytest.approx(5.0, rel=1e-6) and moved @ radial == pytest.approx(5.0, rel=1e-6)
    look = np.array([[2000.0, 1700.0, 0.0]])
    assert np.allclose(lens.project(look), cam.project(look))
    assert lens.zoomed(2.0).distortion_px == 5.0
