"""The 2D analysis of one frame (SPEC 3): segment, thin, prune, describe,
and in wet mode the grasp decision of every object (SPEC 4)."""

from __future__ import annotations

import numbers
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from fibrobot_core.analysis.params import VisionParams
from fibrobot_core.errors import BadInputError
from fibrobot_core.grasp.wet import Obstacle, WetGraspDecision, inspect_wet
from fibrobot_core.modes import MODES
from fibrobot_core.params import validate
from fibrobot_core.vision.bit_depth import significant_bits as significant_bits_of
from fibrobot_core.vision.centerline import MIN_CONTRAST, FiberMeasure, measure_fiber
from fibrobot_core.vision.defects import repair_defects
from fibrobot_core.vision.frame_checks import check_backlit_frame
from fibrobot_core.vision.frame_warnings import code_of
from fibrobot_core.vision.frames import as_grey_frame, check_saturation
from fibrobot_core.vision.illumination import FlatField, correct_illumination, estimate_background
from fibrobot_core.vision.limits import MAX_UM_PER_PX, MIN_UM_PER_PX
from fibrobot_core.vision.params import MeasureParams
from fibrobot_core.vision.segmentation import MIN_DEBRIS_PX, Debris, grey_scale_factor, segment, skeleton_of
from fibrobot_core.vision.skeleton import describe_skeleton

SCHEMA_VERSION = 1


@dataclass
class DetectedObject:
    """One object of a frame.  Pixel coordinates are (u, v) = (column, row) of
    the full frame; ``mask`` and ``skeleton`` are crops at ``bbox_px``'s corner.

    A fiber's ``length_px``/``length_um``, ``width_um`` and ``curl`` are
    measured on its sub-pixel centerline and edges (``centerline_px``, tip to
    tip; :mod:`fibrobot_core.vision.centerline`); ``length_steps_um`` is the
    count of the skeleton's pixel steps (SPEC 3.4 before issue 15), which is
    also the length of bonds and other objects.  ``path_px`` (the pixel path)
    is what the grasp rules and overlays walk."""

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
    wet_grasp: WetGraspDecision | None = None  # wet mode only
    um_per_px: float = 1.0
    length_steps_um: float = 0.0
    centerline_px: np.ndarray | None = field(default=None, repr=False)  # (K, 2) float (u, v), tip to tip

    def to_dict(self) -> dict[str, Any]:
        out = {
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
            "length_steps_um": round(self.length_steps_um, 3),
            "tips_px": None if self.centerline_px is None
            else np.round(self.centerline_px[[0, -1]], 2).tolist(),
        }
        if self.wet_grasp is not None:
            out.update(self.wet_grasp.to_dict(self.um_per_px))
        return out


@dataclass
class AnalysisResult:
    um_per_px: float
    objects: list[DetectedObject]
    image_shape: tuple[int, int]
    mode: str = "wet"
    path: str | None = None
    error: str | None = None
    warnings: list[str] = field(default_factory=list)
    timings_s: dict[str, float] = field(default_factory=dict)
    debris: list[Obstacle] = field(default_factory=list, repr=False)  # particles set aside: obstacles for the jaws
    defect_pixels: int = 0  # hot and dead pixels repaired before the analysis

    def to_dict(self) -> dict[str, Any]:
        return {
            "path": self.path,
            "um_per_px": self.um_per_px,
            "mode": self.mode,
            "error": self.error,
            "warnings": list(self.warnings),
            "warning_codes": [code_of(w) for w in self.warnings],
            "defect_pixels": self.defect_pixels,
            "objects": [o.to_dict() for o in self.objects],
        }


def _to_uv(rc: np.ndarray, v0: int, u0: int) -> np.ndarray:
    if len(rc) == 0:
        return np.empty((0, 2), dtype=np.int64)
    return np.column_stack([rc[:, 1] + u0, rc[:, 0] + v0])


def _forced_full_scale(image, params: VisionParams, significant_bits: int | None) -> int | None:
    """The saturation level of a 16-bit frame when its depth is already known."""
    bits = params.segmentation.sixteen_bit_depth or significant_bits
    return 2**bits - 1 if bits and np.asarray(image).dtype == np.uint16 else None


def _measure(frame: np.ndarray, object_class: str, path_uv: np.ndarray, width_px: float, um_per_px: float,
             params: VisionParams) -> FiberMeasure | None:
    """A fiber's sub-pixel measures, or None (not a fiber, the 'steps'
    method, or too few cross-sections found both edges)."""
    m: MeasureParams = params.measure
    if object_class != "fiber" or m.method != "edges":
        return None
    return measure_fiber(
        frame, path_uv, width_guess_px=width_px, max_width_px=params.skeleton.max_fiber_width_um / um_per_px,
        spacing_px=m.station_spacing_um / um_per_px, smoothing_px=m.smoothing_um / um_per_px,
        edge_level=m.edge_level, denoise_px=params.segmentation.denoise_px,
        min_contrast=MIN_CONTRAST * grey_scale_factor(frame, params.segmentation),
    )


def analyze_image(
    image: np.ndarray,
    *,
    um_per_px: float,
    params: VisionParams | None = None,
    mode: str = "wet",
    flat_field: FlatField | None = None,
    significant_bits: int | None = None,
    name: str = "image",
) -> AnalysisResult:
    """Analyse one 2D frame (uint8 or uint16, or as :func:`as_grey_frame` accepts).

    ``mode``: "wet" (default) adds the wet-fiber grasp decision of every object
    (:mod:`fibrobot_core.grasp.wet`); "dry-fiber" and "bond" give the 2D
    analysis of one view, whose grasp points come from the stereo
    reconstruction of two views.  ``flat_field``: the imaging profile's dark
    and backlight frames, used when ``params.illumination.method`` is
    "flat-field" (:mod:`fibrobot_core.vision.illumination`).
    ``significant_bits``: what the source says of a 16-bit frame's depth (the
    camera's pixel format, :func:`~fibrobot_core.vision.bit_depth.bits_of_pixel_format`;
    a TIFF file's metadata); ``segmentation.sixteen_bit_depth`` (when not 0)
    overrides it, and without either the values decide, with a warning
    (:mod:`fibrobot_core.vision.bit_depth`).  ``name`` starts the warnings
    (the file's name).  Returns an :class:`AnalysisResult`; raises
    :class:`BadInputError` for a frame that cannot be analysed (the message
    says why).
    """
    if mode not in MODES:
        raise BadInputError(f"mode must be one of {', '.join(MODES)}; got {mode!r}")
    if (isinstance(um_per_px, bool) or not isinstance(um_per_px, numbers.Real)
            or not MIN_UM_PER_PX <= float(um_per_px) <= MAX_UM_PER_PX):
        raise BadInputError(
            f"um_per_px must be a pixel size from {MIN_UM_PER_PX:g} to {MAX_UM_PER_PX:g} µm, got {um_per_px!r}"
        )
    um_per_px = float(um_per_px)
    params = VisionParams() if params is None else params
    if not isinstance(params, VisionParams):
        raise BadInputError(f"params must be a VisionParams, got {type(params).__name__}")
    validate(params)
    t0 = time.perf_counter()
    if significant_bits is not None and (isinstance(significant_bits, bool)
                                         or not isinstance(significant_bits, numbers.Integral)
                                         or not 8 <= significant_bits <= 16):
        raise BadInputError(f"significant_bits must be 8 to 16, got {significant_bits!r}")
    frame, warnings = as_grey_frame(image, name=name,
                                   full_scale=_forced_full_scale(image, params, significant_bits))
    bits, bit_warnings = significant_bits_of(frame, forced=params.segmentation.sixteen_bit_depth,
                                             known=significant_bits, name=name)
    warnings += bit_warnings
    if frame.dtype == np.uint16 and bits < 16:
        check_saturation(frame, 2**bits - 1, name)
    if frame.dtype == np.uint16 and bits != params.segmentation.sixteen_bit_depth:
        params = replace(params, segmentation=replace(params.segmentation, sixteen_bit_depth=bits))
    t_checked = time.perf_counter()
    if flat_field is not None and not isinstance(flat_field, FlatField):
        raise BadInputError(f"flat_field must be a FlatField, got {type(flat_field).__name__}")
    scale = grey_scale_factor(frame, params.segmentation)
    known = None
    if (params.illumination.method == "flat-field" and flat_field is not None
            and flat_field.shape == frame.shape):
        known = flat_field.defect_map()
    frame, n_defects = repair_defects(frame, params.illumination.defect_delta * scale, known)
    background = estimate_background(frame, params.illumination.background_window_um / um_per_px, scale)
    warnings += check_backlit_frame(frame, background, params.illumination, scale=scale, name=name)
    frame, corrected = correct_illumination(
        frame, params.illumination, um_per_px=um_per_px, scale=scale, flat_field=flat_field, name=name,
        background=background)
    warnings += corrected
    max_spur_px = int(round(params.skeleton.max_spur_um / um_per_px))
    # half the widest fiber: the reach of the local ridge brightness (edge
    # refinement) and how much of a skeleton branch may go missing
    radius_px = max(1, int(np.ceil(params.skeleton.max_fiber_width_um / um_per_px / 2)))
    t1 = time.perf_counter()
    debris: list[Debris] = []
    min_debris_px = max(MIN_DEBRIS_PX, params.segmentation.min_debris_diameter_um / um_per_px)
    segmented = segment(frame, params.segmentation, max_spur_px, radius_px, debris, min_debris_px)
    t2 = time.perf_counter()
    objects = []
    h, w = frame.shape
    measure_s = 0.0
    for obj in segmented:
        skel = skeleton_of(obj.mask, max_spur_px)
        v0, u0, v1, u1 = obj.bbox
        desc = describe_skeleton(skel, obj.mask, um_per_px=um_per_px, params=params.skeleton)
        path_uv = _to_uv(desc.path_rc, v0, u0)
        tm = time.perf_counter()
        measured = _measure(frame, desc.object_class, path_uv, desc.width_px, um_per_px, params)
        measure_s += time.perf_counter() - tm
        length_px = desc.length_px if measured is None else measured.length_px
        width_px = desc.width_px if measured is None or measured.width_px is None else measured.width_px
        objects.append(
            DetectedObject(
                id=len(objects) + 1,
                object_class=desc.object_class,
                reason=desc.reason,
                bbox_px=(u0, v0, u1 - 1, v1 - 1),
                end_points_px=_to_uv(desc.end_points_rc, v0, u0),
                branch_points_px=_to_uv(desc.branch_points_rc, v0, u0),
                path_px=path_uv,
                length_px=length_px,
                length_um=length_px * um_per_px,
                width_um=width_px * um_per_px,
                curl=desc.curl if measured is None else measured.curl,
                threshold=obj.threshold,
                touches_border=obj.touches_border,
                mask=obj.mask,
                skeleton=skel[1:-1, 1:-1].astype(bool),
                um_per_px=float(um_per_px),
                length_steps_um=desc.length_px * um_per_px,
                centerline_px=None if measured is None else measured.centerline_uv,
            )
        )
    t3 = time.perf_counter()
    particles = [Obstacle(-1 - i, (d.bbox[1], d.bbox[0], d.bbox[3] - 1, d.bbox[2] - 1), d.mask)
                 for i, d in enumerate(debris)]
    if mode == "wet":
        obstacles = objects + particles
        decisions = inspect_wet(objects, um_per_px=um_per_px, image_shape=(h, w), params=params.grasp_wet,
                                obstacles=obstacles)
        for obj, decision in zip(objects, decisions):
            obj.wet_grasp = decision
    t4 = time.perf_counter()
    return AnalysisResult(
        um_per_px=float(um_per_px),
        objects=objects,
        image_shape=(h, w),
        mode=mode,
        warnings=warnings,
        debris=particles,
        defect_pixels=n_defects,
        timings_s={"check": t_checked - t0, "correct": t1 - t_checked, "segment": t2 - t1,
                   "describe": t3 - t2 - measure_s, "measure": measure_s,
                   "inspect": t4 - t3, "total": t4 - t0},
    )
