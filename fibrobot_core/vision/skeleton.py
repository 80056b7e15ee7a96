"""Skeleton analysis (SPEC 3.4): end and branch points, ordered path, length,
width, curl and the class fiber / bond / other with its reason; the shortest
path between two skeleton pixels."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from fibrobot_core.errors import BadInputError
from fibrobot_core.vision._mask_kernels import distances_to_background
from fibrobot_core.vision._skeleton_kernels import (
    classify_pixels,
    foreground_indices,
    geodesic_path,
    skeleton_length,
)
from fibrobot_core.vision.neighbourhood import IS_BRANCH_POINT, IS_END_POINT
from fibrobot_core.vision.params import SkeletonParams
from fibrobot_core.vision.thinning import pad_binary

WIDTH_SAMPLES = 300


@dataclass
class SkeletonDescription:
    """Everything in pixel coordinates of the crop: points are (row, col)."""

    object_class: str
    reason: str
    end_points_rc: np.ndarray  # (K, 2)
    branch_points_rc: np.ndarray  # (B, 2), one per cluster of branch pixels
    path_rc: np.ndarray  # (N, 2), ordered end to end for a fiber, else empty
    length_px: float
    width_px: float
    curl: float | None


def _rc(flat: np.ndarray, w: int) -> np.ndarray:
    """Flat indices in a padded image -> (row, col) in the unpadded crop."""
    return np.column_stack([flat // w - 1, flat % w - 1]).astype(np.int64)


def shortest_path(skeleton: np.ndarray, start_rc, goal_rc) -> tuple[np.ndarray, float]:
    """The shortest 8-connected path along ``skeleton`` ((M, N), foreground
    where non-zero) from pixel ``start_rc`` to ``goal_rc`` (row, col), with
    steps of 1 and sqrt 2 px.

    Returns ((K, 2) int64 (row, col) from start to goal, length in px); a
    (0, 2) array and -1.0 when the goal cannot be reached.

    >>> path, length = shortest_path(np.eye(4, dtype=bool), (0, 0), (3, 3))
    >>> path.tolist(), round(length, 3)
    ([[0, 0], [1, 1], [2, 2], [3, 3]], 4.243)
    """
    skeleton = np.asarray(skeleton)
    if skeleton.ndim != 2:
        raise BadInputError(f"shortest_path() needs a 2D skeleton, got shape {skeleton.shape}")
    padded = pad_binary(skeleton)
    w = padded.shape[1]
    ends = []
    for name, (r, c) in (("start", start_rc), ("goal", goal_rc)):
        r, c = int(r), int(c)
        if not (0 <= r < skeleton.shape[0] and 0 <= c < skeleton.shape[1]) or not skeleton[r, c]:
            raise BadInputError(f"shortest_path(): the {name} ({r}, {c}) is not a skeleton pixel")
        ends.append((r + 1) * w + c + 1)
    path_flat, length = geodesic_path(padded, ends[0], ends[1])
    return _rc(path_flat, w), float(length)


def _cluster_points(points: np.ndarray) -> np.ndarray:
    """Merge 8-adjacent branch pixels into one branch point each: the member
    nearest the cluster's centroid.  ``points``: (K, 2) rows and columns."""
    k = len(points)
    if k <= 1:
        return points
    if k > 400:  # a tangle: label the pixels instead of comparing all pairs
        canvas = np.zeros(tuple(points.max(axis=0) + 1), dtype=np.uint8)
        canvas[points[:, 0], points[:, 1]] = 1
        _n, lab_img = cv2.connectedComponents(canvas, connectivity=8)
        labels = lab_img[points[:, 0], points[:, 1]]
        return _nearest_to_centroids(points, labels)
    # connected components of the "touching" graph by label propagation;
    # K is small (a handful of junctions), so the K x K matrix is cheap
    touching = np.abs(points[:, None, :] - points[None, :, :]).max(axis=2) <= 1
    labels = np.arange(k)
    while True:
        merged = np.where(touching, labels[None, :], k).min(axis=1)
        if np.array_equal(merged, labels):
            break
        labels = merged
    return _nearest_to_centroids(points, labels)


def _nearest_to_centroids(points: np.ndarray, labels: np.ndarray) -> np.ndarray:
    chosen = []
    for lab in np.unique(labels):
        members = points[labels == lab]
        centre = members.mean(axis=0)
        chosen.append(members[np.argmin(((members - centre) ** 2).sum(axis=1))])
    return np.array(sorted(map(tuple, chosen)), dtype=np.int64)


def describe_skeleton(
    skeleton_padded: np.ndarray,
    mask: np.ndarray,
    *,
    um_per_px: float,
    params: SkeletonParams,
) -> SkeletonDescription:
    """Describe one object's pruned skeleton (padded, see ``pad_binary``);
    ``mask`` is the mask whose distance transform gives the width."""
    w = skeleton_padded.shape[1]
    ends_flat, branch_flat = classify_pixels(skeleton_padded, IS_END_POINT, IS_BRANCH_POINT)
    ends = _rc(ends_flat, w)
    branches = _cluster_points(_rc(branch_flat, w))

    skel_flat = foreground_indices(skeleton_padded)
    n_skel = skel_flat.size
    # the width is a median: a few hundred evenly spread skeleton pixels pin it
    # down to well under a pixel, at a fraction of the cost for long fibers
    sample = skel_flat[:: max(1, n_skel // WIDTH_SAMPLES)]
    rows, cols = sample // w - 1, sample % w - 1
    max_radius = int(max(mask.shape))  # no cap in practice: the search stops at the nearest edge
    skel_dist = distances_to_background(mask.view(np.uint8), rows, cols, max_radius)
    # the edge lies half a pixel beyond the last object pixel; a skeleton pixel
    # sits on the centre line or half a pixel off it, -0.5 px on average
    width_px = float(max(0.0, 2.0 * np.median(skel_dist) - 0.5)) if n_skel else 0.0

    empty = np.empty((0, 2), dtype=np.int64)
    n_end, n_branch = len(ends), len(branches)
    if n_skel == 0:
        return SkeletonDescription("other", "empty skeleton", ends, branches, empty, 0.0, width_px, None)
    if n_end == 2 and n_branch == 0:
        path_flat, length = geodesic_path(skeleton_padded, ends_flat[0], ends_flat[1])
        if length < 0:  # two pieces: cannot happen for one component, but never guess
            return SkeletonDescription(
                "other", "skeleton is not connected", ends, branches, empty,
                float(skeleton_length(skeleton_padded)), width_px, None,
            )
        path = _rc(path_flat, w)
        chord = float(np.hypot(*(path[-1] - path[0]).astype(float)))
        curl = float(length / chord) if chord > 0 else None
        return SkeletonDescription("fiber", "", ends, branches, path, float(length), width_px, curl)

    length = float(skeleton_length(skeleton_padded))
    if n_end == 4 and n_branch in (1, 2):
        if n_branch == 2:
            gap_um = float(np.hypot(*(branches[0] - branches[1]).astype(float))) * um_per_px
            if gap_um > params.bond_branch_distance_um:
                reason = (
                    f"overlap: branch points {gap_um:.0f} µm apart "
                    f"(a bond allows {params.bond_branch_distance_um:.0f} µm)"
                )
                return SkeletonDescription("other", reason, ends, branches, empty, length, width_px, None)
        return SkeletonDescription("bond", "", ends, branches, empty, length, width_px, None)
    if n_end == 0:
        reason = "loop: no end points" if n_branch == 0 else f"tangle: no end points, {n_branch} branch points"
    elif n_branch == 0:
        reason = f"{n_end} end point{'s' if n_end != 1 else ''} and no branch point"
    else:
        reason = f"tangle or overlap: {n_end} end points, {n_branch} branch points"
    return SkeletonDescription("other", reason, ends, branches, empty, length, width_px, None)
