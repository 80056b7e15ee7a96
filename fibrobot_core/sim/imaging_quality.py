"""What the analysis made of a generated frame under an imaging condition
(:mod:`fibrobot_core.sim.imaging_conditions`), against the scene's truth.

- an *isolated* fiber touches no other fiber (its mask, grown by 3 px, holds
  no other fiber's pixel);
- it is *found whole* when one object of class "fiber" covers at least half
  of its pixels and at least 90 % of its centerline, and no other object holds
  5 % or more of that centerline;
- a fiber (isolated or not) is *broken* when two or more objects each hold 5 %
  of its centerline, or the largest less than 90 % (as
  :func:`fibrobot_core.sim.quality.segmentation_quality`);
- a *false fiber* is an object of class "fiber" of which less than half lies
  on fibers (grown by 3 px for the blur);
- the *graspable set* is the fibers (by index) whose object is graspable,
  each object counted for the fiber it covers most.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from fibrobot_core.analysis.image import AnalysisResult
from fibrobot_core.sim.quality import FOUND_SHARE, INTACT_SHARE, SHARE_NOTICED, label_image
from fibrobot_core.sim.render import FiberTruth

GROW_PX = 3


@dataclass(frozen=True)
class ConditionQuality:
    n_fibers: int
    n_isolated: int
    whole: int
    broken: int
    false_fibers: int
    graspable: frozenset[int]
    length_errors: tuple[float, ...]  # signed, relative, of the isolated fibers found whole

    @property
    def detection(self) -> float:
        return self.whole / self.n_isolated if self.n_isolated else 1.0

    @property
    def breakage(self) -> float:
        return self.broken / self.n_fibers if self.n_fibers else 0.0


def jaccard(a: frozenset[int], b: frozenset[int]) -> float:
    """|a & b| / |a | b| (1 when both are empty)."""
    union = a | b
    return len(a & b) / len(union) if union else 1.0


def _truth_labels(truths: list[FiberTruth], shape: tuple[int, int]) -> tuple[np.ndarray, set[int]]:
    """Full-frame map of grown fiber masks (index + 1; -1 where two overlap)
    and the indices of the isolated fibers."""
    owner = np.zeros(shape, dtype=np.int32)
    kernel = np.ones((2 * GROW_PX + 1, 2 * GROW_PX + 1), np.uint8)
    touching: set[int] = set()
    for t in truths:
        v0, u0, v1, u1 = t.bbox
        pad = GROW_PX
        big = np.zeros((v1 - v0 + 2 * pad, u1 - u0 + 2 * pad), np.uint8)
        big[pad:-pad, pad:-pad] = t.mask
        grown = cv2.dilate(big, kernel).view(bool)
        gv0, gu0 = v0 - pad, u0 - pad
        cv0, cu0 = max(0, gv0), max(0, gu0)
        cv1, cu1 = min(shape[0], gv0 + big.shape[0]), min(shape[1], gu0 + big.shape[1])
        g = grown[cv0 - gv0:cv1 - gv0, cu0 - gu0:cu1 - gu0]
        view = owner[cv0:cv1, cu0:cu1]
        others = np.unique(view[g & (view != 0)])
        for o in others:
            if o > 0:
                touching.add(int(o) - 1)
            touching.add(t.index)
        view[g & (view == 0)] = t.index + 1
        view[g & (view > 0) & (view != t.index + 1)] = -1
    isolated = {t.index for t in truths} - touching
    return owner, isolated


def condition_quality(truths: list[FiberTruth], result: AnalysisResult) -> ConditionQuality:
    """Score ``result`` against the fibers ``truths`` rendered in its frame."""
    labels = label_image(result)
    h, w = labels.shape
    owner, isolated = _truth_labels(truths, (h, w))
    by_id = {o.id: o for o in result.objects}
    whole = broken = 0
    length_errors: list[float] = []
    for t in truths:
        v0, u0, v1, u1 = t.bbox
        ids = labels[v0:v1, u0:u1][t.mask]
        ids = ids[ids > 0]
        uv = np.rint(t.centerline_px).astype(int)
        inside = (uv[:, 0] >= 0) & (uv[:, 0] < w) & (uv[:, 1] >= 0) & (uv[:, 1] < h)
        along = labels[uv[inside, 1], uv[inside, 0]]
        n = max(1, along.size)
        sharing = [i for i in np.unique(along[along > 0]) if np.count_nonzero(along == i) >= SHARE_NOTICED * n]
        if ids.size == 0:
            continue
        values, counts = np.unique(ids, return_counts=True)
        best = int(values[np.argmax(counts)])
        intact = len(sharing) <= 1 and np.count_nonzero(along == best) >= INTACT_SHARE * n
        if counts.max() >= FOUND_SHARE * t.mask.sum() and not intact:
            broken += 1
        if (t.index in isolated and intact and counts.max() >= FOUND_SHARE * t.mask.sum()
                and by_id[best].object_class == "fiber"):
            whole += 1
            # the fiber's physical length as drawn, tip to tip (what the analysis measures)
            length_errors.append(by_id[best].length_um / result.um_per_px / t.tip_to_tip_px - 1.0)
    false_fibers = 0
    graspable: set[int] = set()
    for obj in result.objects:
        u0, v0, _u1, _v1 = obj.bbox_px
        mh, mw = obj.mask.shape
        under = owner[v0:v0 + mh, u0:u0 + mw][obj.mask]
        if obj.object_class == "fiber" and np.count_nonzero(under != 0) < 0.5 * under.size:
            false_fibers += 1
        if obj.wet_grasp is not None and obj.wet_grasp.graspable:
            ids = under[under > 0]
            if ids.size:
                values, counts = np.unique(ids, return_counts=True)
                graspable.add(int(values[np.argmax(counts)]) - 1)
    return ConditionQuality(
        n_fibers=len(truths), n_isolated=len(isolated), whole=whole, broken=broken, false_fibers=false_fibers,
        graspable=frozenset(graspable), length_errors=tuple(length_errors),
    )
