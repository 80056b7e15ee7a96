"""Camera matrices: normalized DLT (Hartley & Zisserman, Alg. 7.1),
projection, reprojection error and decomposition into K, R, t (SPEC 5).

Shapes: image points (N, 2) pixels (u, v); world points (N, 3) in the
calibration frame (µm on the rig); a camera matrix P is (3, 4).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fibrobot_core.errors import BadInputError

MIN_POINTS = 6


def _as_points(points, dim: int, name: str) -> np.ndarray:
    arr = np.asarray(points, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != dim:
        raise BadInputError(f"{name} must be an (N, {dim}) array, got shape {arr.shape}")
    return arr


def check_correspondences(image_points, world_points) -> tuple[np.ndarray, np.ndarray]:
    """Both as float arrays, or :class:`BadInputError` naming what is wrong."""
    uv = _as_points(image_points, 2, "image_points")
    xyz = _as_points(world_points, 3, "world_points")
    if len(uv) != len(xyz):
        raise BadInputError(f"{len(uv)} image points but {len(xyz)} world points: they must correspond one to one")
    bad = ~(np.isfinite(uv).all(axis=1) & np.isfinite(xyz).all(axis=1))
    if bad.any():
        raise BadInputError(f"{int(bad.sum())} correspondence(s) contain NaN or inf (first: index "
                            f"{int(np.flatnonzero(bad)[0])}); drop them before solving")
    if len(uv) < MIN_POINTS:
        raise BadInputError(f"a camera matrix needs at least {MIN_POINTS} correspondences, got {len(uv)}")
    centred = xyz - xyz.mean(axis=0)
    s = np.linalg.svd(centred, compute_uv=False)
    if s[0] == 0 or s[2] < 1e-6 * s[0]:
        raise BadInputError("the world points are coplanar (or collinear): a camera matrix needs depth variation; "
                            "move the calibration trajectory through the depth of view as well")
    return uv, xyz


def normalizing_transform(points: np.ndarray) -> np.ndarray:
    """The similarity T that moves ``points`` (N, d) to their centroid and
    scales them to mean distance sqrt(d) from it: (d+1, d+1)."""
    d = points.shape[1]
    centre = points.mean(axis=0)
    mean_dist = np.mean(np.linalg.norm(points - centre, axis=1))
    scale = np.sqrt(d) / mean_dist if mean_dist > 0 else 1.0
    T = np.eye(d + 1)
    T[:d, :d] *= scale
    T[:d, d] = -scale * centre
    return T


def _homogeneous(points: np.ndarray) -> np.ndarray:
    return np.column_stack([points, np.ones(len(points))])


def _fix_sign_and_scale(P: np.ndarray, world_points: np.ndarray) -> np.ndarray:
    P = P / np.linalg.norm(P)
    depth = _homogeneous(world_points) @ P[2]
    if np.median(depth) < 0:  # the points must lie in front of the camera
        P = -P
    return P


def dlt(image_points, world_points) -> np.ndarray:
    """Normalized DLT: the (3, 4) camera matrix mapping ``world_points``
    (N, 3) to ``image_points`` (N, 2), N >= 6, not all coplanar.

    P is scaled to unit Frobenius norm with the sign that gives the points
    positive depth (w = P[2] . X > 0).
    """
    uv, xyz = check_correspondences(image_points, world_points)
    T = normalizing_transform(uv)
    U = normalizing_transform(xyz)
    x = _homogeneous(uv) @ T.T
    X = _homogeneous(xyz) @ U.T
    n = len(x)
    A = np.zeros((2 * n, 12))
    A[0::2, 4:8] = -x[:, 2:3] * X
    A[0::2, 8:12] = x[:, 1:2] * X
    A[1::2, 0:4] = x[:, 2:3] * X
    A[1::2, 8:12] = -x[:, 0:1] * X
    _, _, vt = np.linalg.svd(A, full_matrices=False)
    P_norm = vt[-1].reshape(3, 4)
    P = np.linalg.solve(T, P_norm @ U)
    return _fix_sign_and_scale(P, xyz)


def project(P: np.ndarray, world_points) -> np.ndarray:
    """(N, 3) world points -> (N, 2) pixels."""
    X = _homogeneous(_as_points(world_points, 3, "world_points"))
    x = X @ np.asarray(P, dtype=np.float64).T
    with np.errstate(divide="ignore", invalid="ignore"):  # a point on the camera's focal plane: inf
        return x[:, :2] / x[:, 2:3]


@dataclass(frozen=True)
class ReprojectionError:
    """Per-point Euclidean errors (px) and their RMS and maximum."""

    per_point_px: np.ndarray
    rms_px: float
    max_px: float


def reprojection_error(P: np.ndarray, image_points, world_points) -> ReprojectionError:
    """RMS = sqrt(mean(du^2 + dv^2)) over the points."""
    uv = _as_points(image_points, 2, "image_points")
    d = np.linalg.norm(project(P, world_points) - uv, axis=1)
    return ReprojectionError(per_point_px=d, rms_px=float(np.sqrt(np.mean(d ** 2))) if len(d) else float("nan"),
                             max_px=float(d.max()) if len(d) else float("nan"))


@dataclass(frozen=True)
class Decomposition:
    """P = scale * K [R | t]: K upper triangular with positive diagonal and
    K[2, 2] = 1, R orthonormal, ``centre`` the camera centre (world units).
    ``left_handed``: the world frame is a mirror image of the camera's
    (det R = -1), as the stage frame x east, y south, z up is."""

    K: np.ndarray
    R: np.ndarray
    t: np.ndarray
    centre: np.ndarray
    left_handed: bool


def decompose(P: np.ndarray, world_points=None) -> Decomposition:
    """K, R, t by RQ decomposition of the left 3x3 block M.

    Sign: with ``world_points`` (any points the camera saw), P is signed so
    that they have positive depth, and a negative det(M) then means a
    left-handed world frame.  Without them, P is signed so that det(M) > 0
    (Hartley & Zisserman's convention, right for right-handed frames; a
    matrix from another tool may come with det(P[:, :3]) < 0, as the Model
    House's do: it is the same camera).  A nearly affine camera (last row ~
    [0 0 0 1], as long-working-distance microscope optics give) has its
    centre far away and a poorly determined K: meaningful only for
    projective cameras.
    """
    P = np.asarray(P, dtype=np.float64)
    if P.shape != (3, 4) or not np.isfinite(P).all():
        raise BadInputError(f"a camera matrix must be a finite (3, 4) array, got shape {P.shape}")
    if abs(np.linalg.det(P[:, :3])) < 1e-300:
        raise BadInputError("the camera matrix's left 3x3 block is singular: no K, R, t")
    if world_points is not None:
        X = _homogeneous(_as_points(world_points, 3, "world_points"))
        if np.median(X @ P[2]) < 0:
            P = -P
        mirror = np.linalg.det(P[:, :3]) < 0
    else:
        if np.linalg.det(P[:, :3]) < 0:
            P = -P
        mirror = False
    F = np.diag([1.0, 1.0, -1.0]) if mirror else np.eye(3)
    M = P[:, :3] @ F  # det > 0
    # RQ via QR of the flipped, transposed matrix
    flip = np.eye(3)[::-1]
    q, r = np.linalg.qr((flip @ M).T)
    K = flip @ r.T @ flip
    R = flip @ q.T
    signs = np.diag(np.sign(np.diag(K)))
    K, R = K @ signs, signs @ R
    scale = K[2, 2]
    K = K / scale
    R = R @ F
    t = np.linalg.solve(K, P[:, 3] / scale)
    return Decomposition(K=K, R=R, t=t, centre=-R.T @ t, left_handed=bool(mirror))
