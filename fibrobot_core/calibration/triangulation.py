"""Triangulation from two or more calibrated views (SPEC 5 and 6).

Linear (DLT) triangulation, optionally refined by minimizing the
reprojection error (Gauss-Newton, all points at once), and the transfer of
a point from one manipulator's frame to another's (SPEC 2).
"""

from __future__ import annotations

import numpy as np

from fibrobot_core.calibration.camera_matrix import project
from fibrobot_core.calibration.distortion import distort_points, undistort_points
from fibrobot_core.errors import BadInputError


def _check(matrices, image_points) -> tuple[np.ndarray, np.ndarray]:
    Ps = np.asarray([np.asarray(P, dtype=np.float64) for P in matrices])
    if Ps.ndim != 3 or Ps.shape[1:] != (3, 4):
        raise BadInputError(f"matrices must be a list of (3, 4) camera matrices, got shape {Ps.shape}")
    if len(image_points) != len(Ps):
        raise BadInputError(f"{len(Ps)} camera matrices but {len(image_points)} lists of image points")
    uv = [np.asarray(p, dtype=np.float64) for p in image_points]
    n = uv[0].shape[0] if uv and uv[0].ndim == 2 else -1
    for k, p in enumerate(uv):
        if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] != n:
            raise BadInputError(f"image points of view {k} must be (N, 2) with the same N in every view, "
                                f"got {p.shape}")
    return Ps, np.stack(uv, axis=0) if uv else np.empty((0, 0, 2))


def triangulate(matrices, image_points, *, refine: bool = False, iterations: int = 5) -> np.ndarray:
    """(N, 3) points from ``matrices`` (a list of (3, 4)) and the matching
    list of (N, 2) image points.

    A point that is NaN in a view is triangulated from the other views; a
    point seen in fewer than two views is NaN.  ``refine`` polishes the
    linear solution by Gauss-Newton on the reprojection error.
    """
    Ps, uv = _check(matrices, image_points)
    n = uv.shape[1]
    seen = np.isfinite(uv).all(axis=2)  # (V, N)
    # rows u * p3 - p1 and v * p3 - p2 per view, stacked: (N, 2V, 4); unseen views give zero rows
    u = np.where(seen, uv[:, :, 0], 0.0)
    v = np.where(seen, uv[:, :, 1], 0.0)
    rows_u = u[:, :, None] * Ps[:, None, 2, :] - Ps[:, None, 0, :]
    rows_v = v[:, :, None] * Ps[:, None, 2, :] - Ps[:, None, 1, :]
    A = np.concatenate([rows_u, rows_v], axis=0) * np.concatenate([seen, seen], axis=0)[:, :, None]
    A = np.transpose(A, (1, 0, 2))  # (N, 2V, 4)
    # each row scaled to unit length, so that views weigh alike whatever P's scale
    norms = np.linalg.norm(A, axis=2, keepdims=True)
    A = np.divide(A, norms, out=np.zeros_like(A), where=norms > 0)
    out = np.full((n, 3), np.nan)
    ok = seen.sum(axis=0) >= 2
    if ok.any():
        out[ok] = _linear_solution(A[ok])
    if refine and ok.any():
        out[ok] = _refine(Ps, uv[:, ok], seen[:, ok], out[ok], iterations)
    return out


def _linear_solution(A: np.ndarray) -> np.ndarray:
    """Least squares of ``A @ (x, y, z, 1) = 0`` per point, (N, 2V, 4) -> (N, 3):
    the 3x3 normal equations (fast, batched), with the homogeneous SVD
    solution where they are ill-conditioned (a point near infinity)."""
    M = np.matmul(np.transpose(A, (0, 2, 1)), A)  # (N, 4, 4)
    lhs, rhs = M[:, :3, :3], -M[:, :3, 3]
    cond_ok = np.linalg.det(lhs) > 1e-12 * np.einsum("nii->n", lhs) ** 3
    X = np.full((len(A), 3), np.nan)
    if cond_ok.any():
        X[cond_ok] = np.linalg.solve(lhs[cond_ok], rhs[cond_ok, :, None])[:, :, 0]
    if not cond_ok.all():
        _, _, vt = np.linalg.svd(A[~cond_ok])
        h = vt[:, -1, :]
        with np.errstate(divide="ignore", invalid="ignore"):
            X[~cond_ok] = h[:, :3] / h[:, 3:4]
    return X


def _refine(Ps: np.ndarray, uv: np.ndarray, seen: np.ndarray, X: np.ndarray, iterations: int) -> np.ndarray:
    """Gauss-Newton on the reprojection error, vectorized over points."""
    X = X.copy()
    for _ in range(iterations):
        Xh = np.column_stack([X, np.ones(len(X))])
        proj = np.matmul(Xh[None], np.swapaxes(Ps, 1, 2))  # (V, N, 3)
        w = proj[:, :, 2:3]
        pred = proj[:, :, :2] / w
        r = np.where(seen[:, :, None], pred - uv, 0.0)  # (V, N, 2)
        # d(pred)/dX = (P[:2, :3] - pred * P[2, :3]) / w
        J = (Ps[:, None, :2, :3] - pred[:, :, :, None] * Ps[:, None, 2:3, :3]) / w[:, :, :, None]
        J = np.where(seen[:, :, None, None], J, 0.0)  # (V, N, 2, 3)
        Jt = np.swapaxes(J, 2, 3)  # (V, N, 3, 2)
        JtJ = np.matmul(Jt, J).sum(axis=0)
        Jtr = np.matmul(Jt, r[:, :, :, None]).sum(axis=0)[:, :, 0]
        try:
            step = np.linalg.solve(JtJ, Jtr[:, :, None])[:, :, 0]
        except np.linalg.LinAlgError:
            break
        X -= step
        if np.max(np.abs(step)) < 1e-12 * max(1.0, float(np.max(np.abs(X)))):
            break
    return X


def transfer_point(points_a, matrices_a, matrices_b, distortions_a=None, distortions_b=None) -> np.ndarray:
    """Points (N, 3) in manipulator A's frame -> the same physical points in
    B's frame: project them into every view with A's matrices, triangulate
    with B's (SPEC 2).  One matrix per camera in each list, same camera order.
    ``distortions_a`` / ``_b``: each camera's radial distortion the frame's
    matrices go with (None: none), so the pixels are the frames' own between the two."""
    pts = np.asarray(points_a, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise BadInputError(f"points must be (N, 3), got {pts.shape}")
    if len(matrices_a) != len(matrices_b) or len(matrices_a) < 2:
        raise BadInputError("transfer needs the same two or more cameras calibrated in both frames")
    da = distortions_a or [None] * len(matrices_a)
    db = distortions_b or [None] * len(matrices_b)
    views = [undistort_points(b, distort_points(a, project(P, pts))) for P, a, b in zip(matrices_a, da, db)]
    return triangulate(matrices_b, views, refine=True)


def backproject_to_plane(P: np.ndarray, image_points, z: float | np.ndarray) -> np.ndarray:
    """(N, 3) points where the rays of ``image_points`` (N, 2) through the
    camera ``P`` meet the plane(s) at height ``z`` (one camera, known
    height: Fibrobot I's fibers lie on the glass)."""
    uv = np.asarray(image_points, dtype=np.float64).reshape(-1, 2)
    zz = np.broadcast_to(np.asarray(z, dtype=np.float64), (len(uv),))
    P = np.asarray(P, dtype=np.float64)
    # (u p3 - p1) . (x, y, z, 1) = 0 and (v p3 - p2) . (x, y, z, 1) = 0, solved for x, y
    ru = uv[:, 0:1] * P[2] - P[0]
    rv = uv[:, 1:2] * P[2] - P[1]
    A = np.stack([ru[:, :2], rv[:, :2]], axis=1)  # (N, 2, 2)
    b = -np.stack([ru[:, 2] * zz + ru[:, 3], rv[:, 2] * zz + rv[:, 3]], axis=1)
    xy = np.linalg.solve(A, b[:, :, None])[:, :, 0]
    return np.column_stack([xy, zz])
