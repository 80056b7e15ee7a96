"""The 2D analysis of one frame: segment, thin, prune, describe (SPEC 3)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fibrobot_core.errors import BadInputError
from fibrobot_core.params import validate
from fibrobot_core.vision.frames import as_grey_frame
from fibrobot_core.vision.params import VisionParams
from fibrobot_core.vision.segmentation import segment, skeleton_of
from fibrobot_core.vision.skeleton import describe_skeleton

SCHEMA_VERSION = 1


@dataclass
class DetectedObject:
    """One object of a frame.  Pixel coordinates are (u, v) = (column, row) of
    the full frame; ``mask`` and ``skeleton`` are crops at ``bbox_px``'s corner."""

    id: int
    object_class: str
    reason: str
    bbox_px: tuple[int, int, int, int]  # u0, v0, u1, v1, inclusive
    end_points_px: np.ndarray
    branch_points_px: np.ndarray
    path_px: np.ndarray
    length_px: float
    length_um: float
    width_um: float
    curl: float | None
    threshold: float
    touches_border: bool
    mask: np.ndarray = field(repr=False)
    skeleton: np.ndarray = field(repr=False)

    def to_dict(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "class": self.object_class,
            "reason": self.reason,
            "bbox_px": list(self.bbox_px),
            "end_points_px": self.end_points_px.tolist(),
            "branch_points_px": self.branch_points_px.tolist(),
            "path_px": self.path_px.tolist(),
            "length_px": round(self.length_px, 3),
            "length_um": round(self.length_um, 3),
            "width_um": round(self.width_um, 3),
            "curl": None if self.curl is None else round(self.curl, 4),
            "threshold": self.threshold,
            "touches_border": self.touches_border,
        }


@dataclass
class AnalysisResult:
    um_per_px: float
    objects: list[DetectedObject]
    image_shape: tuple[int, int]
    path: str | None = None
    error: str | None = None
    warnings: list[str] = field(default_factory=list)
    timings_s: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {
            "path": self.path,
            "um_per_px": self.um_per_px,
            "error": self.error,
            "warnings": list(self.warnings),
            "objects": [o.to_dict() for o in self.objects],
        }


def _to_uv(rc: np.ndarray, v0: int, u0: int) -> np.ndarray:
    if len(rc) == 0:
        return np.empty((0, 2), dtype=np.int64)
    return np.column_stack([rc[:, 1] + u0, rc[:, 0] + v0])


def analyze_image(
    image: np.ndarray,
    *,
    um_per_px: float,
    params: VisionParams | None = None,
) -> AnalysisResult:
    """Analyse one 2D frame (uint8 or uint16, or as :func:`as_grey_frame` accepts).

    Returns an :class:`AnalysisResult`; raises :class:`BadInputError` for a
    frame that cannot be analysed (the message says why).
    """
    if not (isinstance(um_per_px, (int, float)) and np.isfinite(um_per_px) and um_per_px > 0):
        raise BadInputError(f"um_per_px must be a positive number, got {um_per_px!r}")
    params = params or VisionParams()
    validate(params)
    t0 = time.perf_counter()
    frame, warnings = as_grey_frame(image)
    max_spur_px = int(round(params.skeleton.max_spur_um / um_per_px))
    # half the widest fiber: the reach of the local ridge brightness (edge
    # refinement) and how much of a skeleton branch may go missing
    radius_px = max(1, int(np.ceil(params.skeleton.max_fiber_width_um / um_per_px / 2)))
    t1 = time.perf_counter()
    segmented = segment(frame, params.segmentation, max_spur_px, radius_px)
    t2 = time.perf_counter()
    objects = []
    h, w = frame.shape
    for obj in segmented:
        skel = skeleton_of(obj.mask, max_spur_px)
        v0, u0, v1, u1 = obj.bbox
        desc = describe_skeleton(skel, obj.mask, um_per_px=um_per_px, params=params.skeleton)
        objects.append(
            DetectedObject(
                id=len(objects) + 1,
                object_class=desc.object_class,
                reason=desc.reason,
                bbox_px=(u0, v0, u1 - 1, v1 - 1),
                end_points_px=_to_uv(desc.end_points_rc, v0, u0),
                branch_points_px=_to_uv(desc.branch_points_rc, v0, u0),
                path_px=_to_uv(desc.path_rc, v0, u0),
                length_px=desc.length_px,
                length_um=desc.length_px * um_per_px,
                width_um=desc.width_px * um_per_px,
                curl=desc.curl,
                threshold=obj.threshold,
                touches_border=obj.touches_border,
                mask=obj.mask,
                skeleton=skel[1:-1, 1:-1].astype(bool),
            )
        )
    t3 = time.perf_counter()
    return AnalysisResult(
        um_per_px=float(um_per_px),
        objects=objects,
        image_shape=(h, w),
        warnings=warnings,
        timings_s={"check": t1 - t0, "segment": t2 - t1, "describe": t3 - t2, "total": t3 - t0},
    )
