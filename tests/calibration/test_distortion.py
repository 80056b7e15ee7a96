"""Radial distortion: the model's two directions, the verdict (applied above
0.5 px in the view, not below), and what applying it is worth to
triangulation."""

from __future__ import annotations

import numpy as np
import pytest

from fibrobot_core.calibration import dlt, estimate_radial_distortion, project, triangulate
from fibrobot_core.calibration.distortion import APPLY_ABOVE_PX, RadialModel, undistort_points
from fibrobot_core.calibration.run import grid_points
from fibrobot_core.errors import BadInputError
from fibrobot_core.sim.optics import fibrobot2_cameras

SHAPE = (2056, 2452)
CENTRE = ((SHAPE[1] - 1) / 2, (SHAPE[0] - 1) / 2)


def _k1_for(corner_shift_px: float) -> float:
    return corner_shift_px / float(np.hypot(*CENTRE)) ** 3


def test_undistort_inverts_distort_and_a_crop_keeps_the_model():
    model = RadialModel(_k1_for(6.0), -2e-16, CENTRE)
    uv = np.random.default_rng(0).uniform([0, 0], [SHAPE[1], SHAPE[0]], (200, 2))
    assert np.allclose(model.undistort(model.distort(uv)), uv, atol=1e-6)
    seen = model.distort(uv)
    corner = (300.0, 120.0)
    assert np.allclose(model.shifted(corner).undistort(seen - corner) + corner, uv, atol=1e-6)
    assert model.max_shift_px(SHAPE) == pytest.approx(abs(np.hypot(*CENTRE) * (model.k1 * np.hypot(*CENTRE) ** 2
                                                                               + model.k2 * np.hypot(*CENTRE) ** 4)))
    assert np.array_equal(undistort_points(None, uv), uv)


def test_a_model_that_folds_the_view_is_refused():
    with pytest.raises(BadInputError, match="folds the image over"):
        RadialModel(-1e-6, 0.0, CENTRE).check_monotonic(SHAPE)


def _views(corner_shift_px: float, noise_px: float, seed: int):
    """A camera looking at a calibration volume and a sweep across the view, its points seen through a lens
    that moves the corners by ``corner_shift_px``."""
    um = 1.5
    cams = fibrobot2_cameras(um_per_px=um, look_at_um=(2000.0, 1700.0, 0.0))
    X = np.vstack([grid_points((2000.0, 1700.0, 0.0), (1070.0, 1070.0, 100.0), (5, 5, 4)),
                   grid_points((2000.0, 1700.0, 0.0), (SHAPE[1] * um - 1300.0, SHAPE[0] * um - 1300.0, 0.0),
                               (5, 5, 1))])
    lens = RadialModel(_k1_for(corner_shift_px), 0.0, CENTRE)
    rng = np.random.default_rng(seed)
    return cams, X, lens, [lens.distort(project(c.P, X)) + rng.normal(0, noise_px, (len(X), 2)) for c in cams]


def test_distortion_above_half_a_pixel_is_applied_and_below_is_not():
    _cams, X, _lens, seen = _views(4.0, 0.2, seed=1)
    found = estimate_radial_distortion(seen[0], X, SHAPE)
    assert found.applied and found.max_shift_px == pytest.approx(4.0, abs=1.0)
    assert "applied" in found.verdict() and "not applied" not in found.verdict()
    for corner in (0.0, 0.3):
        _cams, X, _lens, seen = _views(corner, 0.05, seed=2)
        small = estimate_radial_distortion(seen[0], X, SHAPE)
        assert not small.applied, small
        assert small.max_shift_px < APPLY_ABOVE_PX and "not applied" in small.verdict()


def test_distortion_within_the_tracking_noise_is_not_applied():
    _cams, X, _lens, seen = _views(0.0, 0.2, seed=3)
    found = estimate_radial_distortion(seen[0], X, SHAPE)
    assert not found.applied and "not applied" in found.verdict()


def test_applying_the_distortion_makes_triangulation_better():
    cams, X, lens, seen = _views(8.0, 0.05, seed=4)
    plain = [dlt(uv, X) for uv in seen]
    models = [estimate_radial_distortion(uv, X, SHAPE).model for uv in seen]
    ideal = [undistort_points(m, uv) for m, uv in zip(models, seen)]
    corrected = [dlt(uv, X) for uv in ideal]
    test = grid_points((2000.0, 1700.0, 20.0), (2400.0, 1700.0, 60.0), (6, 6, 2))
    rng = np.random.default_rng(5)
    views = [lens.distort(project(c.P, test)) + rng.normal(0, 0.05, (len(test), 2)) for c in cams]
    without = np.linalg.norm(triangulate(plain, views, refine=True) - test, axis=1)
    with_it = np.linalg.norm(triangulate(corrected, [undistort_points(m, v) for m, v in zip(models, views)],
                                         refine=True) - test, axis=1)
    assert with_it.mean() < 0.5 * without.mean() and with_it.max() < without.max()
