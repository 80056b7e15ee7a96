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
