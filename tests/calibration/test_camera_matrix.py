"""DLT, projection, decomposition and triangulation, against exact synthetic
cameras and the real Model House data (issue 5's figures made tests)."""

from __future__ import annotations

import numpy as np
import pytest

from fibrobot_core.calibration import (
    decompose,
    dlt,
    estimate_radial_distortion,
    project,
    reprojection_error,
    robust_dlt,
    transfer_point,
    triangulate,
)
from fibrobot_core.errors import BadInputError
from fibrobot_core.sim.optics import fibrobot2_cameras
from tests.calibration.house import load_house, view_correspondences


@pytest.fixture(scope="module")
def house(shared_data):
    return load_house(shared_data)


def _grid(n=5, span=1000.0, depth=200.0):
    g = np.linspace(-span / 2, span / 2, n)
    z = np.linspace(-depth / 2, depth / 2, 4)
    return np.array([(x, y, w) for x in g for y in g for w in z]) + [2000.0, 1700.0, 100.0]


def test_dlt_recovers_an_exact_camera_with_unit_norm_and_positive_depth():
    cam = fibrobot2_cameras(um_per_px=1.5, look_at_um=(2000.0, 1700.0, 0.0))[0]
    X = _grid()
    P = dlt(project(cam.P, X), X)
    assert np.linalg.norm(P) == pytest.approx(1.0)
    assert (np.column_stack([X, np.ones(len(X))]) @ P[2] > 0).all()
    truth = cam.P / np.linalg.norm(cam.P) * np.sign(cam.P[2] @ [2000, 1700, 100, 1])
    assert np.abs(P - truth).max() < 1e-9
    assert reprojection_error(P, project(cam.P, X), X).max_px < 1e-6


def test_decomposition_gives_back_k_r_and_the_centre():
    cam = fibrobot2_cameras(um_per_px=1.5, look_at_um=(2000.0, 1700.0, 0.0))[1]
    d = decompose(-7.0 * cam.P, world_points=_grid(3))  # any scale, either sign
    assert np.allclose(d.K, cam.K, rtol=1e-9, atol=1e-6) and np.allclose(d.R, cam.R, atol=1e-9)
    assert np.allclose(d.centre, cam.centre_um, atol=1e-4)
    assert d.left_handed and np.linalg.det(d.R) == pytest.approx(-1.0)  # x east, y south, z up


def test_dlt_on_the_model_house_matches_the_published_matrices(house):
    points, matrices, corners, nview = house
    for v in range(10):
        uv, X, _ = view_correspondences(points, corners, nview, v)
        ours = reprojection_error(dlt(uv, X), uv, X).rms_px
        published = reprojection_error(matrices[v], uv, X).rms_px
        assert ours <= published + 0.05, v
        assert 0.3 < published < 0.9  # the data's own figure (its README: 0.39-0.84 px)


def test_decomposing_a_published_matrix_with_negative_determinant(house):
    P = house[1][0]
    assert np.linalg.det(P[:, :3]) < 0
    d = decompose(P)
    assert d.K[0, 0] > 0 and d.K[1, 1] > 0 and np.linalg.det(d.R) == pytest.approx(1.0)
    Pn = d.K @ np.column_stack([d.R, d.t])
    X = house[0][:20]
    assert np.abs(project(Pn, X) - project(P, X)).max() < 1e-6


def test_triangulating_views_0_and_1_reproduces_the_published_points(house):
    points, matrices, corners, nview = house
    both = (nview[:, 0] >= 0) & (nview[:, 1] >= 0)
    uv0 = corners[0][nview[both, 0]]
    uv1 = corners[1][nview[both, 1]]
    for refine in (False, True):
        X = triangulate([matrices[0], matrices[1]], [uv0, uv1], refine=refine)
        err = np.linalg.norm(X - points[both], axis=1)
        assert np.median(err) <= 0.02, refine


def test_triangulation_uses_every_view_that_sees_a_point(house):
    points, matrices, corners, nview = house
    views = [np.full((len(points), 2), np.nan) for _ in range(10)]
    for v in range(10):
        seen = nview[:, v] >= 0
        views[v][seen] = corners[v][nview[seen, v]]
    X = triangulate(matrices, views, refine=True)
    counts = (nview >= 0).sum(axis=1)
    assert np.isnan(X[counts < 2]).all() and np.isfinite(X[counts >= 2]).all()
    err = np.linalg.norm(X[counts >= 2] - points[counts >= 2], axis=1)
    assert np.median(err) < 0.02


def test_noisy_stereo_triangulation_is_unbiased_and_refinement_does_not_hurt():
    cams = fibrobot2_cameras(um_per_px=1.5, look_at_um=(2000.0, 1700.0, 0.0))
    rng = np.random.default_rng(0)
    X = _grid(6)
    uv = [project(c.P, X) + rng.normal(0, 0.2, (len(X), 2)) for c in cams]
    lin = triangulate([c.P for c in cams], uv)
    ref = triangulate([c.P for c in cams], uv, refine=True)

    def reprojection(Y):
        return sum(np.sum((project(c.P, Y) - p) ** 2) for c, p in zip(cams, uv))

    assert reprojection(ref) <= reprojection(lin)  # what refinement minimizes
    e_lin, e_ref = np.linalg.norm(lin - X, axis=1), np.linalg.norm(ref - X, axis=1)
    assert np.mean(e_ref) < 1.01 * np.mean(e_lin) and np.mean(e_ref) < 1.0
    assert np.abs(np.mean(ref - X, axis=0)).max() < 0.1  # no systematic offset


def test_a_point_in_one_view_only_is_nan_and_fewer_than_two_views_is_all_nan():
    cams = fibrobot2_cameras(um_per_px=1.5, look_at_um=(2000.0, 1700.0, 0.0))
    X = _grid(3)
    uv = [project(c.P, X) for c in cams]
    uv[1][4] = np.nan
    out = triangulate([c.P for c in cams], uv)
    assert np.isnan(out[4]).all() and np.allclose(np.delete(out, 4, axis=0), np.delete(X, 4, axis=0), atol=1e-6)
    assert np.isnan(triangulate([cams[0].P], [uv[0]])).all()


@pytest.mark.parametrize("image, world, message", [
    (np.zeros((5, 2)), np.zeros((5, 3)), "at least 6"),
    (np.zeros((8, 2)), np.zeros((7, 3)), "8 image points but 7 world points"),
    (np.zeros((8, 3)), np.zeros((8, 3)), r"\(N, 2\)"),
    (np.full((8, 2), np.nan), np.random.default_rng(0).random((8, 3)), "NaN or inf"),
    (np.random.default_rng(0).random((9, 2)),
     np.column_stack([np.random.default_rng(1).random((9, 2)), np.zeros(9)]), "coplanar"),
])
def test_bad_correspondences_are_named(image, world, message):
    with pytest.raises(BadInputError, match=message):
        dlt(image, world)


def test_robust_solve_rejects_wrong_marker_positions():
    cam = fibrobot2_cameras(um_per_px=1.5, look_at_um=(2000.0, 1700.0, 0.0))[0]
    rng = np.random.default_rng(3)
    X = _grid(6)
    uv = project(cam.P, X) + rng.normal(0, 0.2, (len(X), 2))
    wrong = rng.choice(len(X), 7, replace=False)
    uv[wrong] += rng.uniform(5, 30, (7, 2)) * rng.choice([-1, 1], (7, 2))
    plain = reprojection_error(dlt(uv, X), project(cam.P, X), X).rms_px
    solved = robust_dlt(uv, X)
    assert sorted(solved.rejected) == sorted(wrong.tolist())
    assert solved.error.rms_px < 0.35 < plain


def test_distortion_verdict():
    cam = fibrobot2_cameras(um_per_px=1.5, look_at_um=(2000.0, 1700.0, 0.0))[0]
    X = _grid(7, span=2800.0)
    ideal = project(cam.P, X)
    flat = estimate_radial_distortion(ideal, X, (2056, 2452))
    assert not flat.significant and flat.max_shift_px < 0.1
    c = np.array([2451 / 2, 2055 / 2])
    rel = ideal - c
    r2 = (rel ** 2).sum(axis=1)
    distorted = c + rel * (1 + 1e-9 * r2)[:, None]  # about 4 px at the corners
    found = estimate_radial_distortion(distorted, X, (2056, 2452))
    assert found.significant and found.k1 == pytest.approx(1e-9, rel=0.1), found


def test_transfer_between_manipulator_frames():
    cams = fibrobot2_cameras(um_per_px=1.5, look_at_um=(2000.0, 1700.0, 0.0))
    a = np.radians(30.0)
    R = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    t = np.array([150.0, -80.0, 20.0])  # frame B = R (frame A) + t
    M = np.vstack([np.column_stack([R, t]), [0, 0, 0, 1]])
    Pa = [c.P for c in cams]
    Pb = [P @ np.linalg.inv(M) for P in Pa]
    X = _grid(3)
    assert np.allclose(transfer_point(X, Pa, Pb), X @ R.T + t, atol=1e-6)
