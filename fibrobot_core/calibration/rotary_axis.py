"""The rotary stage's axis from one feature tracked at several stage angles
(SPEC 5): the feature's 3D positions lie on a circle about the axis; a
plane fit gives the direction, a circle fit in that plane the centre.

Features are small bright blobs under the backlight (debris particles on
the glass): ``bright_blobs`` finds them; ``follow`` keeps to the same one
from one angle to the next by nearest neighbour, which holds when the
angle steps are small against the spacing of the blobs.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from fibrobot_core.errors import BadInputError


@dataclass(frozen=True)
class RotaryAxis:
    """In the calibration frame (µm): a point on the axis (the circle's
    centre), the unit direction (a positive stage angle turns points about it
    by the right-hand rule, in this frame's coordinates), the feature's
    radius about it and the fit's RMS residual."""

    centre_um: tuple[float, float, float]
    direction: tuple[float, float, float]
    radius_um: float
    rms_um: float
    angles_deg: tuple[float, ...]
    # the followed particle's thickness, taken as its smaller width seen from above: the
    # particle lies on the glass, so the glass is half of it below the centre
    feature_height_um: float = 0.0

    @property
    def glass_z_um(self) -> float:
        return float(self.centre_um[2] - self.feature_height_um / 2)

    def to_dict(self) -> dict:
        return {"centre_um": [round(v, 3) for v in self.centre_um], "direction": [round(v, 6) for v in self.direction],
                "radius_um": round(self.radius_um, 3), "rms_um": round(self.rms_um, 3),
                "angles_deg": list(self.angles_deg), "feature_height_um": round(self.feature_height_um, 3)}


def fit_circle_3d(points_um: np.ndarray, angles_deg=()) -> RotaryAxis:
    pts = np.asarray(points_um, dtype=np.float64)
    pts = pts[np.isfinite(pts).all(axis=1)]
    if len(pts) < 4:
        raise BadInputError(f"the rotary axis needs the feature at 4 or more angles, got {len(pts)} triangulated")
    centroid = pts.mean(axis=0)
    _, s, vt = np.linalg.svd(pts - centroid)
    if s[1] < 1e-6 * max(s[0], 1e-12):
        raise BadInputError("the tracked feature did not move in a circle (collinear positions): rotate further, "
                            "or pick a feature farther from the axis")
    normal = vt[2] if vt[2][2] >= 0 else -vt[2]
    e1, e2 = vt[0], np.cross(normal, vt[0])
    xy = np.column_stack([(pts - centroid) @ e1, (pts - centroid) @ e2])
    # algebraic (Kasa) circle fit: x^2 + y^2 + D x + E y + F = 0
    A = np.column_stack([xy, np.ones(len(xy))])
    b = -(xy ** 2).sum(axis=1)
    D, E, F = np.linalg.lstsq(A, b, rcond=None)[0]
    cx, cy = -D / 2, -E / 2
    radius = float(np.sqrt(max(cx ** 2 + cy ** 2 - F, 0.0)))
    centre = centroid + cx * e1 + cy * e2
    angles = np.asarray(angles_deg, dtype=np.float64)
    if len(angles) == len(pts) and len(pts) >= 2:
        # orient the axis so that a positive stage angle turns points right-handedly about it
        # (seen from the circle's centre: the centroid of an arc lies off it and would mislead)
        rel = pts - centre
        turn = np.sum(np.cross(rel[:-1], rel[1:]) @ normal * np.sign(np.diff(angles)))
        if turn < 0:
            normal = -normal
    in_plane = np.hypot(xy[:, 0] - cx, xy[:, 1] - cy) - radius
    off_plane = (pts - centroid) @ normal
    rms = float(np.sqrt(np.mean(in_plane ** 2 + off_plane ** 2)))
    return RotaryAxis(centre_um=tuple(map(float, centre)), direction=tuple(map(float, normal)), radius_um=radius,
                      rms_um=rms, angles_deg=tuple(float(a) for a in angles_deg))


BACKGROUND_CELL_PX = 32  # the background is estimated on cells this large (a debris particle is smaller)
NOISE_SIGMAS = 8.0  # what stands out of the background by more than this many sigmas of its noise is bright


def bright_mask(image: np.ndarray) -> np.ndarray:
    """What stands out bright (uint8 0/255): the frame less its slowly varying background (a real
    backlight is uneven and vignetted: the median of 32 px cells over 5 x 5 cells), with single hot
    pixels taken out (3 x 3 median), above the noise by NOISE_SIGMAS robust sigmas.  A threshold
    this low keeps a fiber whole where it runs along a polarizer and dims, so that its brighter
    stretches are not taken for compact particles (a threshold between the grey levels, Otsu's,
    cuts such a fiber into blobs that change as the stage turns)."""
    frame = image.astype(np.float32)
    h, w = frame.shape
    coarse = cv2.resize(frame, (max(1, w // BACKGROUND_CELL_PX), max(1, h // BACKGROUND_CELL_PX)),
                        interpolation=cv2.INTER_AREA)
    if min(coarse.shape) >= 7:
        coarse = cv2.medianBlur(coarse, 5)
    background = cv2.resize(coarse, (w, h), interpolation=cv2.INTER_LINEAR)
    lifted = cv2.medianBlur(frame - background, 3)
    sample = lifted[::4, ::4]
    centre = float(np.median(sample))
    sigma = max(1.4826 * float(np.median(np.abs(sample - centre))), 1e-3 * float(max(frame.max(), 1.0)))
    return np.where(lifted > centre + NOISE_SIGMAS * sigma, 255, 0).astype(np.uint8)


def bright_blobs(image: np.ndarray, *, max_area_px: int = 2000, min_area_px: int = 12) -> np.ndarray:
    """(N, 2) centroids of small, compact bright blobs (debris under the backlight)."""
    n, _labels, stats, centroids = cv2.connectedComponentsWithStats(bright_mask(image), connectivity=8)
    out = []
    for i in range(1, n):
        x, y, w, h, area = stats[i]
        if min_area_px <= area <= max_area_px and area >= 0.4 * w * h and max(w, h) <= 3 * min(w, h):
            out.append(centroids[i])
    return np.array(out).reshape(-1, 2)


def blob_minor_axis_px(image: np.ndarray, point_px) -> float:
    """The smaller full width (px) of the bright blob at ``point_px``, from its
    second moments (a filled ellipse's full axis is four standard deviations)."""
    _n, labels = cv2.connectedComponents(bright_mask(image), connectivity=8)
    u, v = (int(round(c)) for c in point_px)
    label = labels[v, u]
    if label == 0:
        return 0.0
    rows, cols = np.nonzero(labels == label)
    cov = np.cov(np.vstack([cols, rows]).astype(float)) if len(rows) > 2 else np.zeros((2, 2))
    return float(4.0 * np.sqrt(max(np.linalg.eigvalsh(cov)[0], 0.0)))


def follow(previous_px: np.ndarray, candidates_px: np.ndarray, max_step_px: float) -> np.ndarray | None:
    """The candidate nearest ``previous_px`` if within ``max_step_px`` and
    clearly nearer than the next one; else None."""
    if len(candidates_px) == 0:
        return None
    d = np.linalg.norm(candidates_px - previous_px, axis=1)
    order = np.argsort(d)
    if d[order[0]] > max_step_px:
        return None
    if len(d) > 1 and d[order[1]] < 1.5 * d[order[0]] + 2.0:
        return None  # ambiguous
    return candidates_px[order[0]]


def rotate_about_axis(points_um, centre_um, direction, angle_deg: float) -> np.ndarray:
    """Where points go when the stage turns by ``angle_deg`` (Rodrigues)."""
    k = np.asarray(direction, dtype=np.float64)
    k = k / np.linalg.norm(k)
    a = np.radians(angle_deg)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    R = np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * (K @ K)
    c = np.asarray(centre_um, dtype=np.float64)
    return (np.asarray(points_um, dtype=np.float64) - c) @ R.T + c
