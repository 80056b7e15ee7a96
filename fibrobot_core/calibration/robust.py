"""Robust camera-matrix solve and radial distortion (SPEC 5).

A wrong marker position (a dot mistaken, a frame grabbed while the stage
still moved) must not spoil a calibration: ``robust_dlt`` finds a consensus
by RANSAC over minimal 6-point samples, then trims iteratively: points
whose reprojection error exceeds ``max(threshold_px, k * robust sigma)``
are rejected and P re-solved from the rest, until nothing changes.  The
rejected indices are reported so that the operator sees them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fibrobot_core.calibration.camera_matrix import (
    MIN_POINTS,
    ReprojectionError,
    check_correspondences,
    dlt,
    project,
    reprojection_error,
)
from fibrobot_core.calibration.distortion import APPLY_ABOVE_PX, RadialModel
from fibrobot_core.errors import BadInputError


@dataclass(frozen=True)
class RobustSolve:
    P: np.ndarray
    inliers: np.ndarray  # bool (N,)
    rejected: list[int]  # indices of the rejected correspondences
    error: ReprojectionError  # on the inliers


def robust_dlt(image_points, world_points, *, threshold_px: float = 1.0, k_sigma: float = 4.0,
               ransac_iterations: int = 200, seed: int = 0, max_outlier_fraction: float = 0.3) -> RobustSolve:
    """The camera matrix from correspondences some of which may be wrong."""
    uv, xyz = check_correspondences(image_points, world_points)
    n = len(uv)
    rng = np.random.default_rng(seed)
    best: np.ndarray | None = None
    best_count = -1
    if n >= 2 * MIN_POINTS:
        for _ in range(ransac_iterations):
            sample = rng.choice(n, MIN_POINTS, replace=False)
            try:
                P = dlt(uv[sample], xyz[sample])
            except BadInputError:
                continue  # a degenerate (coplanar) sample
            d = np.linalg.norm(project(P, xyz) - uv, axis=1)
            inliers = d < 10 * threshold_px
            count = int(inliers.sum())
            if count > best_count:
                best, best_count = inliers, count
                if count == n:
                    break
    inliers = best if best is not None and best_count >= MIN_POINTS else np.ones(n, dtype=bool)
    for _ in range(20):
        P = dlt(uv[inliers], xyz[inliers])
        d = np.linalg.norm(project(P, xyz) - uv, axis=1)
        sigma = 1.4826 * np.median(d[inliers])  # robust spread of the good points
        new = d <= max(threshold_px, k_sigma * sigma)
        if new.sum() < MIN_POINTS:
            break
        if np.array_equal(new, inliers):
            break
        inliers = new
    if (~inliers).sum() > max_outlier_fraction * n:
        raise BadInputError(f"{int((~inliers).sum())} of {n} correspondences disagree with any single camera "
                            "matrix: check the marker tracking (or whether the stage moved between frames)")
    P = dlt(uv[inliers], xyz[inliers])
    return RobustSolve(P=P, inliers=inliers, rejected=[int(i) for i in np.flatnonzero(~inliers)],
                       error=reprojection_error(P, uv[inliers], xyz[inliers]))


@dataclass(frozen=True)
class RadialDistortion:
    """u_d = c + (u - c)(1 + k1 r^2 + k2 r^4), r = |u - c| in pixels, c the
    image centre (:mod:`.distortion`).  ``max_shift_px`` is the largest
    move of a point anywhere in the image, ``max_shift_sigma_px`` its
    standard error from the fit; ``applied`` when it is above
    :data:`~.distortion.APPLY_ABOVE_PX` and three standard errors (a
    distortion the points cannot tell from their own noise is not applied);
    ``significant``: above the given tolerance with the fit lowering the RMS
    reprojection error noticeably (the report's older verdict)."""

    k1: float
    k2: float
    centre_px: tuple[float, float]
    max_shift_px: float
    rms_before_px: float
    rms_after_px: float
    significant: bool
    max_shift_sigma_px: float = 0.0
    applied: bool = False
    reach: float = 0.0  # the farthest point's radius, as a share of the corner's

    @property
    def model(self) -> RadialModel:
        return RadialModel(self.k1, self.k2, self.centre_px)

    def verdict(self) -> str:
        """One sentence for the report."""
        shift = f"moves points by up to {self.max_shift_px:.2f} ± {self.max_shift_sigma_px:.2f} px in the view"
        if self.applied:
            return f"radial distortion {shift}: applied"
        why = (f"at most {APPLY_ABOVE_PX:g} px" if self.max_shift_px <= APPLY_ABOVE_PX
               else "not distinguishable from the tracking noise")
        return f"radial distortion {shift}: not applied ({why})"


K2_REACH = 0.8  # k2 is fitted only when the points reach this share of the corner's radius


def estimate_radial_distortion(image_points, world_points, image_shape: tuple[int, int], *,
                               tolerance_px: float = 0.1) -> RadialDistortion:
    """P, k1 and k2 together by Levenberg-Marquardt on the reprojection
    error, from the DLT's P and k = 0 (SPEC 5 reports k1 ~ 1e-10,
    k2 ~ 1e-15 on the real rig: negligible; this says whether that holds).
    k2 only when the points reach out to ``K2_REACH`` of the corner's
    radius: nearer in, the r^4 term is an extrapolation the points cannot
    pin down."""
    from scipy.optimize import least_squares

    uv, xyz = check_correspondences(image_points, world_points)
    h, w = image_shape
    c = np.array([(w - 1) / 2, (h - 1) / 2])
    r_max2 = float(np.sum(c ** 2))
    P0 = dlt(uv, xyz)
    rms_before = reprojection_error(P0, uv, xyz).rms_px
    reach = float(np.sqrt(np.max(np.sum((uv - c) ** 2, axis=1)) / r_max2))
    with_k2 = reach >= K2_REACH

    def model(params):
        P = params[:12].reshape(3, 4)
        rel = project(P, xyz) - c
        q = np.sum(rel ** 2, axis=1) / r_max2  # (r / r_max)^2: conditioned
        k2 = params[13] if with_k2 else 0.0
        return c + rel * (1 + params[12] * q + k2 * q ** 2)[:, None]

    start = np.concatenate([P0.ravel(), [0.0, 0.0] if with_k2 else [0.0]])
    fit = least_squares(lambda p: (model(p) - uv).ravel(), start, method="lm")
    k1n = float(fit.x[12])
    k2n = float(fit.x[13]) if with_k2 else 0.0
    k1, k2 = k1n / r_max2, k2n / r_max2 ** 2
    rms_after = float(np.sqrt(np.mean(np.sum((model(fit.x) - uv) ** 2, axis=1))))
    radial = RadialModel(k1, k2, (float(c[0]), float(c[1])))
    max_shift = radial.max_shift_px(image_shape)
    # the corner's shift, sqrt(r_max2) (k1n + k2n), and its standard error from the fit's covariance
    dof = max(len(fit.fun) - len(fit.x), 1)
    scale = np.linalg.norm(fit.jac, axis=0)  # columns of very different sizes (P's entries, k): balanced first
    scale[scale == 0] = 1.0
    js = fit.jac / scale  # P's overall scale is free (a null direction): the pseudo-inverse leaves it out
    cov = np.linalg.pinv(js.T @ js) / np.outer(scale, scale) * float(np.sum(fit.fun ** 2)) / dof
    grad = np.zeros(len(fit.x))
    grad[12:] = 1.0
    sigma = float(np.sqrt(max(grad @ cov @ grad, 0.0)) * np.sqrt(r_max2))
    significant = max_shift > tolerance_px and rms_after < 0.9 * rms_before
    applied = max_shift > APPLY_ABOVE_PX and max_shift > 3.0 * sigma
    return RadialDistortion(k1=k1, k2=k2, centre_px=(float(c[0]), float(c[1])), max_shift_px=max_shift,
                            rms_before_px=rms_before, rms_after_px=rms_after, significant=bool(significant),
                            max_shift_sigma_px=sigma, applied=bool(applied), reach=reach)
