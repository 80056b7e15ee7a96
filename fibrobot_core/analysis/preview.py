"""What the imaging setup wizard counts on a frame's analysis: objects by
class, debris, objects at the image border, and objects that the thresholds
used broke apart (how the operator tunes the segmentation per zoom)."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from fibrobot_core.analysis.image import AnalysisResult
from fibrobot_core.analysis.params import VisionParams
from fibrobot_core.vision.frames import as_grey_frame
from fibrobot_core.vision.segmentation import grey_scale_factor, smooth


@dataclass(frozen=True)
class SegmentationPreview:
    """What the imaging setup wizard shows for one camera."""

    objects: int  # objects segmented (debris set aside)
    fibers: int  # of those, single fibers (the others: bonds, networks, clutter)
    bonds: int
    debris: int  # particles below the debris size
    broken: int  # objects at T_low that fall apart into several objects at the thresholds used
    border: int  # objects cut by the image border

    def summary(self) -> str:
        return (f"{self.objects} objects ({self.fibers} fibers, {self.bonds} bonds), {self.debris} debris, "
                f"{self.broken} broken, {self.border} at the border")


def preview_counts(image, result: AnalysisResult, params: VisionParams) -> SegmentationPreview:
    """The counts the operator tunes by: how many objects ``result`` (the
    analysis of ``image`` with ``params``) found, and how many of the objects
    that stand whole at T_low were broken into several objects by the
    thresholds used (too high a threshold breaks a dim fiber; SPEC 3.1: the
    iterative method avoids it, a global threshold does not)."""
    frame, _warnings = as_grey_frame(image)
    seg = params.segmentation
    h, w = frame.shape
    labels = np.zeros((h, w), dtype=np.int32)
    for o in result.objects:  # each detected object painted with its id
        u0, v0, u1, v1 = o.bbox_px
        crop = labels[v0:v1 + 1, u0:u1 + 1]
        crop[o.mask[: crop.shape[0], : crop.shape[1]]] = o.id
    broken = 0
    inside = labels > 0
    if inside.any():
        # the objects whole at T_low (the iterative method's own objects; under a global threshold
        # below T_low, at that threshold)
        reference = seg.t_low if seg.method == "iterative" else min(seg.t_low, seg.global_threshold)
        low = reference * grey_scale_factor(frame, seg)
        whole = np.greater_equal(smooth(frame, seg.denoise_px), low).view(np.uint8)
        n, low_labels = cv2.connectedComponents(whole, connectivity=8)
        pairs = np.unique(np.stack([low_labels[inside], labels[inside]], axis=1), axis=0)
        pairs = pairs[pairs[:, 0] > 0]
        broken = int(np.sum(np.bincount(pairs[:, 0], minlength=n) > 1))
    kinds = [o.object_class for o in result.objects]
    return SegmentationPreview(objects=len(kinds), fibers=kinds.count("fiber"), bonds=kinds.count("bond"),
                               debris=len(result.debris), broken=broken,
                               border=sum(1 for o in result.objects if o.touches_border))
