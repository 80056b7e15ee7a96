"""3D centerline of a fiber from its ordered paths in two calibrated views.

``reconstruct_curve(P1, P2, path1_px, path2_px)`` matches the paths (the
dense epipolar match by default, the thesis's curvature change points as
the alternative), triangulates every correspondence, resamples the curve to
at most ``max_step_um`` between points and gives each point a 1-sigma
uncertainty (µm) from the triangulation geometry: the image noise
``sigma_px`` in both views plus, in view 2, the along-path slack of the
match where the path runs close to the epipolar direction.

Method choice (``method="auto"``): the epipolar match is used when it is
consistent -- median reprojection residual at most ``max_residual_px`` and
no more than ``max_uncertain_share`` of its points with an uncertainty
above ``max_uncertainty_um``; otherwise the curvature match if it is
consistent; otherwise the better of the two, with ``reason`` saying why it
is not to be trusted (typically: the fiber runs along the epipolar
direction, east-west on Fibrobot II, and the stage should turn it).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from fibrobot_core.calibration.camera_matrix import project
from fibrobot_core.calibration.triangulation import backproject_to_plane, triangulate
from fibrobot_core.errors import BadInputError
from fibrobot_core.stereo.curvature_match import match_curvature
from fibrobot_core.stereo.curves import arc_length, points_at, resample
from fibrobot_core.stereo.epipolar import fundamental_matrix
from fibrobot_core.stereo.epipolar_match import match_epipolar

METHODS = ("auto", "epipolar", "curvature")
OUTLIER_PX = 20.0  # correspondences with a larger residual are dropped before the curve is built


@dataclass(frozen=True)
class CurveReconstruction:
    centerline_um: np.ndarray  # (N, 3), ordered end to end, consecutive points <= max_step_um apart
    uncertainty_um: np.ndarray  # (N,) 1-sigma, the largest axis of each point's error ellipsoid
    method: str  # "epipolar" or "curvature"
    correspondences: np.ndarray  # (M, 2, 2): [[u1, v1], [u2, v2]] per matched pair
    residual_px: float  # median reprojection residual of the correspondences
    ambiguous_share: float  # share of correspondences along the epipolar direction
    reason: str | None  # why the result is not to be trusted, or None
    matched_share: float = 1.0  # the smaller share of either path's length that the match covers

    @property
    def length_um(self) -> float:
        return float(arc_length(self.centerline_um)[-1]) if len(self.centerline_um) > 1 else 0.0


def _check_path(path, name: str) -> np.ndarray:
    p = np.asarray(path, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 2:
        raise BadInputError(f"{name} must be an ordered (N, 2) path of pixels with N >= 2, got shape {p.shape}")
    if not np.isfinite(p).all():
        raise BadInputError(f"{name} contains NaN or inf")
    return p


def pixel_size_um(P: np.ndarray, near_um: np.ndarray) -> float:
    """µm per pixel of camera P near a point (from the projection's derivative)."""
    X = np.asarray(near_um, dtype=np.float64)
    d = [np.linalg.norm(project(P, (X + e)[None])[0] - project(P, X[None])[0]) for e in np.eye(3) * 10.0]
    return 10.0 / max(np.sqrt(np.mean(np.square(d)) * 1.5), 1e-12)


def orient_second_path(P1, P2, path1: np.ndarray, path2: np.ndarray) -> np.ndarray:
    """``path2`` reversed if that puts its first end on path1's first end's epipolar line."""
    F = fundamental_matrix(P1, P2)

    def d(u1, u2):
        line = F @ np.array([u1[0], u1[1], 1.0])
        return abs(line @ np.array([u2[0], u2[1], 1.0])) / np.hypot(line[0], line[1])

    forward = d(path1[0], path2[0]) + d(path1[-1], path2[-1])
    backward = d(path1[0], path2[-1]) + d(path1[-1], path2[0])
    return path2[::-1].copy() if backward < forward else path2


def _uncertainty(P1, P2, X: np.ndarray, tangent2: np.ndarray, sin_angle: np.ndarray, sigma_px: float) -> np.ndarray:
    """sqrt of the largest eigenvalue of each point's covariance (µm)."""
    def jac(P):
        Xh = np.column_stack([X, np.ones(len(X))])
        x = Xh @ P.T
        w = x[:, 2:3]
        uv = x[:, :2] / w
        return (P[None, :2, :3] - uv[:, :, None] * P[None, 2:3, :3]) / w[:, :, None]  # (N, 2, 3)

    J1, J2 = jac(np.asarray(P1, float)), jac(np.asarray(P2, float))
    slack = (sigma_px / np.maximum(sin_angle, 0.05)) ** 2
    S2 = sigma_px ** 2 * np.eye(2)[None] + slack[:, None, None] * tangent2[:, :, None] * tangent2[:, None, :]
    H = np.einsum("nij,nik->njk", J1, J1) / sigma_px ** 2 + np.einsum("nij,nik,nkl->njl", J2,
                                                                      np.linalg.inv(S2), J2)
    cov = np.linalg.inv(H)
    return np.sqrt(np.linalg.eigvalsh(cov)[:, -1])


def _tangents(path: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Unit tangents of ``path`` at the points ``at`` (nearest path point)."""
    from scipy.spatial import cKDTree

    t = np.gradient(path, axis=0)
    t /= np.linalg.norm(t, axis=1, keepdims=True) + 1e-12
    return t[cKDTree(path).query(at)[1]]


def _bridge_ambiguous(P1, X: np.ndarray, uv1: np.ndarray, ambiguous: np.ndarray) -> np.ndarray:
    """Where the match is ambiguous, keep the view-1 ray but take the height
    interpolated (by view-1 arc length) between the unambiguous neighbours:
    the curve stays on what view 1 sees and its height does not follow an
    arbitrary match."""
    good = ~ambiguous
    if good.all() or good.sum() < 2:
        return X
    s = arc_length(uv1)
    z = np.interp(s, s[good], X[good, 2])
    out = X.copy()
    out[ambiguous] = backproject_to_plane(P1, uv1[ambiguous], z[ambiguous])
    return out


def _build(P1, P2, uv1, uv2, method: str, sigma_px: float, max_step_um: float, path2: np.ndarray,
           ambiguous: np.ndarray | None, epipolar_px: np.ndarray | None = None) -> CurveReconstruction:
    """Triangulate and resample; the residual is the reprojection residual or,
    for a match already refined onto the epipolar lines (zero residual by
    construction), the partners' epipolar distances before refinement."""
    X = triangulate([P1, P2], [uv1, uv2], refine=True)
    ok = np.isfinite(X).all(axis=1)
    X, uv1, uv2 = X[ok], uv1[ok], uv2[ok]
    res = np.maximum(np.linalg.norm(project(P1, X) - uv1, axis=1), np.linalg.norm(project(P2, X) - uv2, axis=1))
    if epipolar_px is not None:
        res = np.maximum(res, epipolar_px[ok])
    # a pair whose rays barely meet (a gross mismatch) triangulates far away: not part of the curve
    sane = res <= OUTLIER_PX
    if sane.sum() < 2:
        raise BadInputError(f"the two paths do not correspond ({method} match): no consistent pair of points")
    X, uv1, uv2, res = X[sane], uv1[sane], uv2[sane], res[sane]
    if ambiguous is not None:
        ambiguous = ambiguous[ok][sane]
        ok = np.ones(len(X), dtype=bool)
    F = fundamental_matrix(P1, P2)
    lines = np.column_stack([uv1, np.ones(len(uv1))]) @ F.T
    normals = lines[:, :2] / (np.hypot(lines[:, 0], lines[:, 1])[:, None] + 1e-300)
    t2 = _tangents(resample(path2, 1.0), uv2)
    sin_angle = np.abs(np.sum(t2 * normals, axis=1))
    if ambiguous is None:
        ambiguous = sin_angle < np.sin(np.radians(12.0))
    sigma = _uncertainty(P1, P2, X, t2, sin_angle, sigma_px)
    X = _bridge_ambiguous(P1, X, uv1, ambiguous)
    s = arc_length(X)
    if len(X) >= 2 and s[-1] > 0:
        keep = np.concatenate([[True], np.diff(s) > 0])
        X, sigma, s = X[keep], sigma[keep], s[keep]
        n = max(2, int(np.ceil(s[-1] / max_step_um)) + 1)
        q = np.linspace(0.0, s[-1], n)
        centerline = points_at(X, s, q)
        uncertainty = np.interp(q, s, sigma)
    else:
        centerline, uncertainty = X, sigma
    return CurveReconstruction(centerline_um=centerline, uncertainty_um=uncertainty, method=method,
                               correspondences=np.stack([uv1, uv2], axis=1),
                               residual_px=float(np.median(res)) if len(res) else float("inf"),
                               ambiguous_share=float(np.mean(ambiguous)) if len(ambiguous) else 1.0, reason=None)


def reconstruct_curve(P1, P2, path1_px, path2_px, *, method: str = "auto", sigma_px: float = 0.5,
                      max_step_um: float = 10.0, orient: bool = True, max_residual_px: float = 1.0,
                      max_uncertainty_um: float = 10.0, max_uncertain_share: float = 0.1,
                      min_matched_share: float = 0.8, k_um: float = 40.0, w_um: float = 20.0) -> CurveReconstruction:
    """The 3D centerline (µm, the matrices' frame) of one curve seen as
    ``path1_px`` in view 1 and ``path2_px`` in view 2 (ordered paths;
    ``orient`` reverses path 2 when its other end corresponds to path 1's
    first).  ``k_um``, ``w_um``: the curvature method's step and smoothing
    window along the path."""
    if method not in METHODS:
        raise BadInputError(f"method {method!r}: allowed {', '.join(METHODS)}")
    p1 = _check_path(path1_px, "path1_px")
    p2 = _check_path(path2_px, "path2_px")
    P1, P2 = np.asarray(P1, dtype=np.float64), np.asarray(P2, dtype=np.float64)
    if P1.shape != (3, 4) or P2.shape != (3, 4):
        raise BadInputError("P1 and P2 must be 3 x 4 camera matrices")
    if orient:
        p2 = orient_second_path(P1, P2, p1, p2)
    results = {}

    def uncertain_share(r: CurveReconstruction) -> float:
        return float(np.mean(r.uncertainty_um > max_uncertainty_um)) if len(r.uncertainty_um) else 1.0

    def consistent(r: CurveReconstruction) -> bool:
        return (r.residual_px <= max_residual_px and uncertain_share(r) <= max_uncertain_share
                and r.matched_share >= min_matched_share)

    def checked(r: CurveReconstruction) -> CurveReconstruction:
        if consistent(r):
            return r
        why = []
        if r.residual_px > max_residual_px:
            why.append(f"the views disagree: median residual {r.residual_px:.2f} px > {max_residual_px:g} px "
                       "(a different object in each view, or a bad calibration)")
        if r.matched_share < min_matched_share:
            why.append(f"only {100 * r.matched_share:.0f}% of the paths correspond: not the same object in both "
                       "views, or one view sees only part of it")
        share = uncertain_share(r)
        if share > max_uncertain_share:
            why.append(f"{100 * share:.0f}% of the curve cannot be placed within {max_uncertainty_um:g} µm "
                       f"({100 * r.ambiguous_share:.0f}% runs along the epipolar direction): rotate the stage "
                       "and look again")
        return replace(r, reason="; ".join(why))

    if method in ("auto", "epipolar"):
        m = match_epipolar(P1, P2, p1, p2)
        results["epipolar"] = replace(_build(P1, P2, m.uv1, m.uv2, "epipolar", sigma_px, max_step_um, p2,
                                             m.ambiguous, m.epipolar_px), matched_share=min(m.matched_share))
        if method == "epipolar" or consistent(results["epipolar"]):
            return checked(results["epipolar"])
    X0 = triangulate([P1, P2], [p1[[0, -1]], p2[[0, -1]]])
    um_per_px = pixel_size_um(P1, np.nanmean(X0, axis=0))
    k = max(2, int(round(k_um / um_per_px)))
    w = max(1, int(round(w_um / um_per_px)))
    uv1, uv2, _pairs = match_curvature(p1, p2, k_px=k, w_px=w)
    results["curvature"] = _build(P1, P2, uv1, uv2, "curvature", sigma_px, max_step_um, p2, None)
    if method == "curvature" or consistent(results["curvature"]):
        return checked(results["curvature"])
    return checked(min(results.values(), key=lambda r: r.residual_px))
