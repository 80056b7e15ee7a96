"""Segmentation (SPEC 3.1): global or per-object iterative threshold, debris
removal by maximum diameter, border flag.

Objects are returned as crops (bounding box + mask) so that nothing after this
step allocates full-frame arrays per object.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from fibrobot_core.vision._mask_kernels import edge_refined_mask, highest_intact_level, label_boxes
from fibrobot_core.vision._skeleton_kernels import branch_labels
from fibrobot_core.vision._thinning_kernel import thin_padded
from fibrobot_core.vision.neighbourhood import GUO_HALL_LUT_EVEN, GUO_HALL_LUT_ODD, IS_BRANCH_POINT
from fibrobot_core.vision.params import SegmentationParams
from fibrobot_core.vision.pruning import prune_padded_inplace


@dataclass
class SegmentedObject:
    """One object: ``mask`` (bool) inside ``bbox`` = (v0, u0, v1, u1), end
    exclusive (the mask's bounding box), found at ``threshold`` (on the 8-bit
    grey scale of the parameters, whatever the image's bit depth).  The
    border flag is that of the whole T_low object.
    """

    bbox: tuple[int, int, int, int]
    mask: np.ndarray
    threshold: float
    touches_border: bool


def grey_scale_factor(image: np.ndarray, params: SegmentationParams) -> float:
    """Factor from the 8-bit grey levels of the parameters to the image's units
    (``sixteen_bit_depth`` 0, not yet resolved: the 16-bit scale)."""
    if image.dtype == np.uint16:
        return (2 ** (params.sixteen_bit_depth or 16) - 1) / 255.0
    return 1.0


def _label(mask_u8: np.ndarray) -> tuple[int, np.ndarray, np.ndarray]:
    """8-connected components and their stats (OpenCV layout); 16-bit labels
    unless there are too many.  The stats are gathered from the foreground
    pixels only, which is cheaper than OpenCV's full-frame pass."""
    try:
        n, labels = cv2.connectedComponents(mask_u8, connectivity=8, ltype=cv2.CV_16U)
    except cv2.error:
        n, labels = cv2.connectedComponents(mask_u8, connectivity=8, ltype=cv2.CV_32S)
    return n, labels, label_boxes(mask_u8, labels, n)


def max_diameter_px(mask: np.ndarray) -> float:
    """Largest distance between two pixel centres of a mask (its maximum Feret
    diameter), from the convex hull."""
    pts = cv2.findNonZero(mask.astype(np.uint8))
    if pts is None:
        return 0.0
    hull = cv2.convexHull(pts).reshape(-1, 2).astype(np.float64)
    if len(hull) < 2:
        return 0.0
    d = hull[:, None, :] - hull[None, :, :]
    return float(np.sqrt((d**2).sum(-1).max()))


def smooth(image: np.ndarray, side_px: int) -> np.ndarray:
    """Mean filter of ``side_px`` x ``side_px`` against sensor noise (a 3x3
    mean cuts the noise about as much as a Gaussian of sigma 1 px, at half the
    cost)."""
    if side_px <= 1:
        return image
    return cv2.blur(image, (side_px, side_px))


def skeleton_of(mask: np.ndarray, max_spur_px: int) -> np.ndarray:
    """Thinned and pruned skeleton of a mask crop, with a one-pixel zero frame."""
    padded = np.zeros((mask.shape[0] + 2, mask.shape[1] + 2), dtype=np.uint8)
    padded[1:-1, 1:-1] = mask
    thin_padded(padded, GUO_HALL_LUT_ODD, GUO_HALL_LUT_EVEN)
    prune_padded_inplace(padded, max_spur_px)
    return padded


@dataclass
class Debris:
    """A particle too small to be a fiber, kept as an obstacle for the jaws:
    ``mask`` inside ``bbox`` = (v0, u0, v1, u1), end exclusive."""

    bbox: tuple[int, int, int, int]
    mask: np.ndarray


MIN_DEBRIS_PX = 5.0  # specks less than this across are noise whatever the pixel size (a hot pixel pair: 4.2 px)


def _objects_at(image: np.ndarray, threshold: float, params: SegmentationParams, debris: list[Debris] | None = None,
                min_debris_px: float = MIN_DEBRIS_PX):
    """Components of (image >= threshold) that are not debris: (bbox, crop mask).
    Debris particles are appended to ``debris`` when given, except specks
    whose maximum diameter is below ``min_debris_px`` (noise)."""
    mask = np.greater_equal(image, threshold).view(np.uint8)
    n, labels, stats = _label(mask)
    h, w = image.shape
    out = []
    d_max = params.max_debris_diameter_px
    extent = stats[:, [cv2.CC_STAT_WIDTH, cv2.CC_STAT_HEIGHT]].astype(np.float64) - 1
    # debris for certain: even the bounding box's diagonal is below d_max
    large = np.hypot(extent[:, 0], extent[:, 1]) >= d_max
    for lab in range(1, n):
        u0, v0, bw, bh, area = stats[lab]
        if not large[lab]:
            if debris is not None and np.hypot(*extent[lab]) >= min_debris_px:
                crop = labels[v0 : v0 + bh, u0 : u0 + bw] == lab
                if max_diameter_px(crop) >= min_debris_px:
                    debris.append(Debris((int(v0), int(u0), int(v0 + bh), int(u0 + bw)), crop))
            continue
        crop = labels[v0 : v0 + bh, u0 : u0 + bw] == lab
        if max(bw, bh) - 1 < d_max and max_diameter_px(crop) < d_max:
            if debris is not None:
                debris.append(Debris((int(v0), int(u0), int(v0 + bh), int(u0 + bw)), crop))
            continue
        out.append(((int(v0), int(u0), int(v0 + bh), int(u0 + bw)), crop))
    touches = [(b[0] == 0 or b[1] == 0 or b[2] == h or b[3] == w) for b, _ in out]
    return out, touches


def refine_edges(
    grey: np.ndarray, low_mask: np.ndarray, core: np.ndarray, fraction: float, radius_px: int
) -> np.ndarray:
    """Put the object's edge where the grey level falls to ``fraction`` of the
    fiber's ridge brightness nearby.

    The highest intact threshold keeps a fiber in one piece, but a threshold
    set for its dim sections leaves the bright ones much narrower than they are
    (and a uniform fiber is cut down to its ridge).  A blurred fiber's half
    maximum lies on its true edge whether the section is bright or dim, so the
    mask becomes the pixels of the T_low object at least ``fraction`` of the
    brightest object pixel within ``radius_px`` (half the widest fiber), plus
    the thresholded ``core``; only what is connected to the core is kept.
    """
    side = 2 * radius_px + 1
    peak = cv2.dilate(grey * low_mask, np.ones((side, side), np.uint8))
    return edge_refined_mask(grey, peak, low_mask.view(np.uint8), core.view(np.uint8), fraction).view(bool)


def segment(
    image: np.ndarray,
    params: SegmentationParams,
    max_spur_px: int,
    end_tolerance_px: int = 10,
    debris: list[Debris] | None = None,
    min_debris_px: float = MIN_DEBRIS_PX,
) -> list[SegmentedObject]:
    """Segment a 2D uint8/uint16 frame into objects (SPEC 3.1).


    ``max_spur_px`` is the pruning length of the reference skeleton (the
    skeleton of the T_low object) of the intact test.  An object is intact at a
    level when one component (ignoring pieces under ``min_fragment_px``) covers,
    within one pixel, at least ``intact_fraction`` of the reference skeleton,
    and of each branch of it all but ``end_tolerance_px`` pixels or that
    fraction: no end and no middle section has dropped out.  Particles less
    than ``min_debris_px`` across are noise and are not added to ``debris``.
    """
    scale = grey_scale_factor(image, params)
    image = smooth(image, params.denoise_px)
    if params.method == "global":
        found, touches = _objects_at(image, params.global_threshold * scale, params, debris, min_debris_px)
        return [
            SegmentedObject(bbox=b, mask=m, threshold=float(params.global_threshold), touches_border=t)
            for (b, m), t in zip(found, touches)
        ]
    t_low = params.t_low * scale
    found, touches = _objects_at(image, t_low, params, debris, min_debris_px)
    levels_8bit = np.arange(params.t_high, params.t_low, -params.t_step, dtype=np.float64)
    levels = np.ceil(levels_8bit * scale).astype(image.dtype)
    objects = []
    for (bbox, low_mask), touch in zip(found, touches):
        v0, u0, v1, u1 = bbox
        crop = np.ascontiguousarray(image[v0:v1, u0:u1])
        reference_padded = skeleton_of(low_mask, max_spur_px)
        ref_padded_px, ref_branch, n_branches = branch_labels(reference_padded, IS_BRANCH_POINT)
        pw = reference_padded.shape[1]
        ref_px = (ref_padded_px // pw - 1) * (pw - 2) + (ref_padded_px % pw - 1)
        piece = np.zeros(low_mask.shape, dtype=np.uint8)
        k = highest_intact_level(
            crop, low_mask.view(np.uint8), ref_px, ref_branch, n_branches, int(end_tolerance_px), levels,
            params.min_fragment_px, params.intact_fraction, piece,
        )
        if k >= 0:
            chosen_mask, chosen_t = piece.view(bool), float(levels_8bit[k])
        else:
            chosen_mask, chosen_t = low_mask, float(params.t_low)
        if params.edge_fraction > 0:
            chosen_mask = refine_edges(crop, low_mask, chosen_mask, params.edge_fraction, end_tolerance_px)
        chosen_mask = fill_small_holes(chosen_mask, params.max_hole_px)
        bbox, chosen_mask = _tighten(bbox, chosen_mask)
        objects.append(
            SegmentedObject(bbox=bbox, mask=chosen_mask, threshold=chosen_t, touches_border=touch)
        )
    return objects


def _tighten(bbox: tuple[int, int, int, int], mask: np.ndarray) -> tuple[tuple[int, int, int, int], np.ndarray]:
    """Shrink a crop to the bounding box of its mask."""
    rows = np.flatnonzero(mask.any(axis=1))
    cols = np.flatnonzero(mask.any(axis=0))
    if rows.size == 0:
        return bbox, mask
    v0, u0 = bbox[0], bbox[1]
    r0, r1, c0, c1 = int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1
    return (v0 + r0, u0 + c0, v0 + r1, u0 + c1), np.ascontiguousarray(mask[r0:r1, c0:c1])


def fill_small_holes(mask: np.ndarray, max_hole_px: int) -> np.ndarray:
    """Fill holes (background enclosed by the object) of at most
    ``max_hole_px`` pixels: noise holes, not the inside of a fiber's loop."""
    if max_hole_px <= 0:
        return mask
    out = np.ascontiguousarray(mask, dtype=np.uint8)
    if out is mask:
        out = out.copy()
    contours, hierarchy = cv2.findContours(out, cv2.RETR_CCOMP, cv2.CHAIN_APPROX_NONE)
    if hierarchy is None:
        return out.view(bool)
    small = []
    for contour, (_next, _prev, _child, parent) in zip(contours, hierarchy[0]):
        # a hole's contour runs through the object pixels around it, so the
        # hole's pixels are the lattice points inside: Pick's theorem
        if parent >= 0 and cv2.contourArea(contour) - 0.5 * len(contour) + 1 <= max_hole_px:
            small.append(contour)
    if small:
        cv2.drawContours(out, small, -1, 1, thickness=cv2.FILLED)
    return out.view(bool)
