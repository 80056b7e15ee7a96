"""Segmentation quality against ground truth, measured the thesis's way
(Table III): detection and breakage ratios, plus the width error."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fibrobot_core.analysis.image import AnalysisResult
from fibrobot_core.sim.render import FiberTruth

FOUND_SHARE = 0.5  # one object covers at least this share of the fiber's pixels
INTACT_SHARE = 0.9  # ... and the largest covers at least this share of its length
SHARE_NOTICED = 0.05  # an object "shares" a fiber when it holds this much of its length


@dataclass(frozen=True)
class SegmentationQuality:
    n_fibers: int
    found: int
    broken: int
    width_errors: tuple[float, ...]  # relative, per found unbroken fiber measured alone

    @property
    def detection_ratio(self) -> float:
        return self.found / self.n_fibers if self.n_fibers else 1.0

    @property
    def breakage_ratio(self) -> float:
        return self.broken / self.n_fibers if self.n_fibers else 0.0

    @property
    def mean_width_error(self) -> float:
        return float(np.mean(self.width_errors)) if self.width_errors else float("nan")


def label_image(result: AnalysisResult) -> np.ndarray:
    """Full-frame int32 image of object ids (0 = background)."""
    labels = np.zeros(result.image_shape, dtype=np.int32)
    for obj in result.objects:
        u0, v0, _u1, _v1 = obj.bbox_px
        h, w = obj.mask.shape
        view = labels[v0 : v0 + h, u0 : u0 + w]
        view[obj.mask] = obj.id
    return labels


def segmentation_quality(truths: list[FiberTruth], result: AnalysisResult) -> SegmentationQuality:
    """Score ``result`` against the fibers ``truths`` rendered in the same frame.

    A fiber is *found* when one object covers at least 50% of its pixels; it is
    *broken* when two or more objects share it (each holding at least 5% of its
    centerline) or the largest covers less than 90% of its centerline length.
    The width error is taken for found, unbroken fibers whose object holds no
    other fiber (crossings merge fibers into one object, whose width is not
    one fiber's).
    """
    labels = label_image(result)
    h, w = labels.shape
    by_id = {o.id: o for o in result.objects}
    owner_of: dict[int, list[int]] = {}
    found = broken = 0
    matched: list[tuple[FiberTruth, int]] = []
    for truth in truths:
        v0, u0, v1, u1 = truth.bbox
        ids = labels[v0:v1, u0:u1][truth.mask]
        ids = ids[ids > 0]
        if ids.size == 0:
            continue
        values, counts = np.unique(ids, return_counts=True)
        best = int(values[np.argmax(counts)])
        if counts.max() < FOUND_SHARE * truth.mask.sum():
            continue
        found += 1
        uv = np.rint(truth.centerline_px).astype(int)
        inside = (uv[:, 0] >= 0) & (uv[:, 0] < w) & (uv[:, 1] >= 0) & (uv[:, 1] < h)
        along = labels[uv[inside, 1], uv[inside, 0]]
        n = max(1, along.size)
        sharing = [i for i in np.unique(along[along > 0]) if np.count_nonzero(along == i) >= SHARE_NOTICED * n]
        if len(sharing) >= 2 or np.count_nonzero(along == best) < INTACT_SHARE * n:
            broken += 1
            continue
        matched.append((truth, best))
        owner_of.setdefault(best, []).append(truth.index)
    errors = []
    for truth, obj_id in matched:
        if len(owner_of[obj_id]) != 1:
            continue
        width_px = by_id[obj_id].width_um / result.um_per_px
        errors.append(abs(width_px - truth.width_px) / truth.width_px)
    return SegmentationQuality(n_fibers=len(truths), found=found, broken=broken, width_errors=tuple(errors))
