"""The dot-grid marker on a gripper jaw, found in an image taken under the
calibration light (SPEC 5): a bright jaw face with dark dots, one corner dot
missing as the orientation mark, or the thesis's full grid.

Found regardless of the jaw's rotation and of its scale, with no pixel size
given: the jaw faces are the bright regions; the dots are the holes in them;
a lattice is fitted to the hole centres (two basis vectors from the nearest
neighbours, so the tilted views' affine distortion does not matter); the
lattice must be the pattern's grid less exactly one corner, and the missing
corner fixes the orientation (rows against columns by their counts, and by
handedness, which a camera looking at the jaw's top face preserves).  A full
grid has the same shape turned 180 degrees (90 when square): of its
orientations the one whose row axis, the way the jaw points, lies nearest the
jaw's known direction in the image (``jaw_heading_deg``, the rig profile's
``[marker] jaw_heading_deg``) is taken, when within ``MAX_HEADING_OFF_DEG`` of it.  Each
dot's centre is its darkness-weighted centroid; a homography from the
pattern's own coordinates to those centres gives the designated dot (the one
next to the missing corner along the first row) with sub-pixel precision,
and its fit residual gives the confidence.  Anything else is "not found".
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from fibrobot_core.calibration.marker_pattern import DEFAULT_PATTERN, MarkerPattern
from fibrobot_core.errors import BadInputError

COARSE = 4  # the jaw faces are looked for at 1/4 resolution
MIN_CONTRAST = 40.0  # grey levels (of 255) between the jaw face and the background
MAX_HEADING_OFF_DEG = 60.0  # a full grid's row axis this far at most from the jaw's known direction


@dataclass(frozen=True)
class MarkerDetection:
    """A found marker: the designated dot's centre (u, v) in pixels, every
    dot's centre by (row, col), the pitch in pixels (mean of the two axes),
    the column axis's direction in the image (degrees, from +u towards +v),
    the homography fit's RMS (px) and a confidence in 0..1."""

    designated_px: tuple[float, float]
    dots_px: dict[tuple[int, int], tuple[float, float]]
    pitch_px: float
    heading_deg: float
    fit_rms_px: float
    confidence: float


def _jaw_regions(image: np.ndarray) -> tuple[list[tuple[int, int, int, int]], float]:
    """Bounding boxes (u0, v0, u1, v1) of the bright regions large enough to
    carry a grid, and the face/background threshold."""
    small = cv2.resize(image, (image.shape[1] // COARSE, image.shape[0] // COARSE), interpolation=cv2.INTER_AREA)
    small8 = small if small.dtype == np.uint8 else cv2.normalize(small, None, 0, 255, cv2.NORM_MINMAX, cv2.CV_8U)
    threshold, face = cv2.threshold(small8, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    bright, dark = small8[face > 0], small8[face == 0]
    if len(bright) == 0 or len(dark) == 0 or float(bright.mean()) - float(dark.mean()) < MIN_CONTRAST:
        return [], float("inf")  # no bright jaw face: noise, or the calibration light is off
    n, _labels, stats, _ = cv2.connectedComponentsWithStats(face, connectivity=8)
    boxes = []
    for i in range(1, n):
        x, y, w, h, area = stats[i]
        if area < 64:  # 8 x 8 coarse pixels: too small for a grid of dots
            continue
        pad = 2
        boxes.append((max(0, (x - pad) * COARSE), max(0, (y - pad) * COARSE),
                      min(image.shape[1], (x + w + pad) * COARSE), min(image.shape[0], (y + h + pad) * COARSE)))
    scale = 1.0 if small.dtype == np.uint8 else (float(small.max()) - float(small.min())) / 255.0
    offset = 0.0 if small.dtype == np.uint8 else float(small.min())
    return boxes, offset + threshold * scale


def _holes(crop: np.ndarray, threshold: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Centres (N, 2) and areas (N,) of the dark holes inside the crop's
    bright region, and the face's grey level."""
    face = (crop > threshold).astype(np.uint8)
    step = 2 if min(crop.shape) > 800 else 1  # big dots: found on every other pixel, refined at full resolution
    n, labels, stats, centroids = cv2.connectedComponentsWithStats(1 - face[::step, ::step], connectivity=4)
    stats = stats * np.array([step, step, step, step, step * step])
    centroids = centroids * step
    h, w = crop.shape[0] // step * step, crop.shape[1] // step * step
    keep = []
    for i in range(1, n):
        x, y, bw, bh, area = stats[i]
        if x == 0 or y == 0 or x + bw >= w - step + 1 or y + bh >= h - step + 1:
            continue  # the background around the jaw, not a hole in it
        if area < 6 * step * step:
            continue  # noise
        keep.append(i)
    sample = crop[::3, ::3][face[::3, ::3].astype(bool)]  # a subsample is plenty for a median
    face_level = float(np.median(sample)) if sample.size else float(threshold)
    return centroids[keep], stats[keep, cv2.CC_STAT_AREA].astype(float), face_level


def _lattice(points: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Integer lattice coordinates (N, 2) of ``points`` and the basis (2, 2)
    (rows a, b), or None when they do not form one lattice."""
    if len(points) < 4:
        return None
    d = np.linalg.norm(points[:, None] - points[None], axis=2)
    np.fill_diagonal(d, np.inf)
    pitch = float(np.median(d.min(axis=1)))
    centre = points[np.argmin(np.linalg.norm(points - points.mean(axis=0), axis=1))]
    near = points[(np.linalg.norm(points - centre, axis=1) < 1.4 * pitch) & (np.linalg.norm(points - centre, axis=1)
                                                                             > 0.6 * pitch)] - centre
    if len(near) < 2:
        return None
    a = near[np.argmin(np.linalg.norm(near, axis=1))]
    cos = np.abs(near @ a) / (np.linalg.norm(near, axis=1) * np.linalg.norm(a))
    b = near[np.argmin(cos)]
    if np.min(cos) > 0.5:  # no second direction
        return None
    basis = np.array([a, b])
    coords = np.linalg.solve(basis.T, (points - centre).T).T
    ij = np.round(coords).astype(int)
    if np.abs(coords - ij).max() > 0.25:
        return None
    return ij - ij.min(axis=0), basis


def _dot_centre(image: np.ndarray, centre: np.ndarray, radius: float, face_level: float) -> np.ndarray:
    """The darkness-weighted centroid of the dot around ``centre``."""
    u0 = max(0, int(np.floor(centre[0] - radius)))
    v0 = max(0, int(np.floor(centre[1] - radius)))
    u1 = min(image.shape[1], int(np.ceil(centre[0] + radius)) + 1)
    v1 = min(image.shape[0], int(np.ceil(centre[1] + radius)) + 1)
    win = image[v0:v1, u0:u1].astype(np.float64)
    vv, uu = np.mgrid[v0:v1, u0:u1]
    inside = (uu - centre[0]) ** 2 + (vv - centre[1]) ** 2 <= radius ** 2
    weight = np.clip(face_level - win, 0.0, None) * inside
    total = weight.sum()
    if total <= 0:
        return centre
    return np.array([(weight * uu).sum() / total, (weight * vv).sum() / total])


def _orientations(ij: np.ndarray, centres: np.ndarray, pattern: MarkerPattern, origin: np.ndarray):
    """Each assignment of (row, col) to the lattice points with the pattern's
    origin (row 0, col 0) at lattice corner ``origin`` that has the pattern's
    counts and handedness: [(assignment, the row axis's direction in degrees)]."""
    extent = ij.max(axis=0) + 1
    step_a = np.array([1 if origin[0] == 0 else -1, 0])
    step_b = np.array([0, 1 if origin[1] == 0 else -1])
    out = []
    for col_step, row_step, n_cols, n_rows in ((step_a, step_b, extent[0], extent[1]),
                                               (step_b, step_a, extent[1], extent[0])):
        if (n_rows, n_cols) != (pattern.rows, pattern.cols):
            continue
        rel = ij - origin
        col = rel @ col_step
        row = rel @ row_step
        at = {(r, c): centres[k] for k, (r, c) in enumerate(zip(row.tolist(), col.tolist()))}
        p01, p10, p11 = at.get((0, 1)), at.get((1, 0)), at.get((1, 1))
        if p01 is None or p10 is None or p11 is None:
            continue
        # handedness: in the image, the column axis turned +90 degrees (towards +v) is the row axis
        col_vec, row_vec = p11 - p10, p11 - p01
        if col_vec[0] * row_vec[1] - col_vec[1] * row_vec[0] <= 0:
            continue
        out.append((list(zip(row.tolist(), col.tolist())), float(np.degrees(np.arctan2(row_vec[1], row_vec[0])))))
    return out


def _angle_off(a_deg: float, b_deg: float) -> float:
    return abs((a_deg - b_deg + 180.0) % 360.0 - 180.0)


def _fit_grid(ij: np.ndarray, centres: np.ndarray, pattern: MarkerPattern, jaw_heading_deg: float | None = None):
    """Match lattice coordinates to the pattern: returns (row, col) per point
    or None.  The lattice must be the grid less exactly one corner, or for a
    full-grid pattern the whole grid, oriented by ``jaw_heading_deg``."""
    extent = ij.max(axis=0) + 1
    if sorted(extent.tolist()) != sorted([pattern.rows, pattern.cols]) or len(ij) != pattern.dot_count:
        return None
    occupied = {tuple(p) for p in ij.tolist()}
    if len(occupied) != len(ij):
        return None
    corners = [(0, 0), (extent[0] - 1, 0), (0, extent[1] - 1), (extent[0] - 1, extent[1] - 1)]
    if pattern.missing_corner:
        missing = [c for c in corners if c not in occupied]
        if len(missing) != 1:
            return None
        found = _orientations(ij, centres, pattern, np.array(missing[0]))
        return found[0][0] if found else None
    if jaw_heading_deg is None:
        return None
    found = [o for c in corners for o in _orientations(ij, centres, pattern, np.array(c))]
    if not found:
        return None
    best, direction = min(found, key=lambda o: _angle_off(o[1], jaw_heading_deg))
    return best if _angle_off(direction, jaw_heading_deg) <= MAX_HEADING_OFF_DEG else None


def find_markers(image: np.ndarray, pattern: MarkerPattern = DEFAULT_PATTERN, *,
                 jaw_heading_deg: float | None = None) -> list[MarkerDetection]:
    """Every marker found in ``image`` (2D uint8 or uint16), best first.
    ``jaw_heading_deg``: the way the jaw points in the image (degrees from +u
    towards +v), which a full grid needs to be oriented."""
    if not isinstance(image, np.ndarray) or image.ndim != 2 or image.size == 0:
        raise BadInputError(f"marker tracking needs a 2D grey image, got {getattr(image, 'shape', type(image))}")
    if not pattern.missing_corner and jaw_heading_deg is None:
        raise BadInputError("a full dot grid (no missing corner) is oriented by the jaw's direction in the image: "
                            "give it ([marker] jaw_heading_deg in the rig profile)")
    boxes, threshold = _jaw_regions(image)
    found = []
    for u0, v0, u1, v1 in boxes:
        crop = image[v0:v1, u0:u1]
        centres, areas, face_level = _holes(crop, threshold)
        if not pattern.dot_count <= len(centres) <= 4 * pattern.rows * pattern.cols:
            continue
        typical = np.median(areas)
        similar = (areas > 0.4 * typical) & (areas < 2.5 * typical)
        centres = centres[similar]
        lattice = _lattice(centres)
        if lattice is None:
            continue
        ij, basis = lattice
        assignment = _fit_grid(ij, centres, pattern, jaw_heading_deg)
        if assignment is None:
            continue
        radius = 0.5 * np.sqrt(typical / np.pi) * 1.6  # a little beyond the dot's edge
        refined = np.array([_dot_centre(crop, c, radius, face_level) for c in centres]) + [u0, v0]
        local = pattern.local_dots()
        src = np.array([local[rc] for rc in assignment], dtype=np.float64)
        H, _ = cv2.findHomography(src, refined, 0)
        if H is None:
            continue
        fitted = cv2.perspectiveTransform(src[None], H)[0]
        rms = float(np.sqrt(np.mean(np.sum((fitted - refined) ** 2, axis=1))))
        pitch_px = float(np.mean(np.linalg.norm(basis, axis=1)))
        confidence = float(np.clip(1.0 - rms / (0.05 * pitch_px), 0.0, 1.0))
        if confidence <= 0:
            continue
        r, c = pattern.designated
        designated = cv2.perspectiveTransform(np.array([[[float(c), float(r)]]]), H)[0, 0]
        origin = cv2.perspectiveTransform(np.array([[[0.0, 0.0], [1.0, 0.0]]]), H)[0]
        heading = float(np.degrees(np.arctan2(*(origin[1] - origin[0])[::-1])))
        found.append(MarkerDetection(designated_px=(float(designated[0]), float(designated[1])),
                                     dots_px={rc: tuple(map(float, p)) for rc, p in zip(assignment, refined)},
                                     pitch_px=pitch_px, heading_deg=heading, fit_rms_px=rms, confidence=confidence))
    return sorted(found, key=lambda m: -m.confidence)


def track_marker(image: np.ndarray, pattern: MarkerPattern = DEFAULT_PATTERN, *,
                 near_px: tuple[float, float] | None = None, min_confidence: float = 0.5,
                 jaw_heading_deg: float | None = None) -> MarkerDetection | None:
    """The one marker to follow, or None ("not found"): the only one found,
    or the one nearest ``near_px`` when several are in view.  Several markers
    and no hint is "not found" too: guessing could calibrate the wrong jaw.
    ``jaw_heading_deg``: as for :func:`find_markers`."""
    found = [m for m in find_markers(image, pattern, jaw_heading_deg=jaw_heading_deg)
             if m.confidence >= min_confidence]
    if not found:
        return None
    if near_px is None:
        return found[0] if len(found) == 1 else None
    return min(found, key=lambda m: np.hypot(m.designated_px[0] - near_px[0], m.designated_px[1] - near_px[1]))
